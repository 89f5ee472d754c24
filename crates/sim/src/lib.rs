//! Simulation (work in progress).
