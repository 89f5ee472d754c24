//! Infrastructure shared by every layer: device selection, seeded RNG, crash-safe files, worker
//! thread pinning and path-addressed parameter access. Depends on nothing else in the crate but
//! [`crate::error`].

pub mod device;
pub mod fsutil;
pub mod model_io;
pub mod rng;
pub mod threads;
