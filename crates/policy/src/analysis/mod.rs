//! Analyses of a model: update directions `ΔW_t` and `d_t` (paper eq. 13) and Table-1-style
//! parameter counts.

pub mod params;
pub mod update_direction;
