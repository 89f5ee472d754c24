//! The mini-VLA policy network and its configuration.

pub mod config;
pub mod layers;
pub mod vla;

pub use config::PolicyConfig;
pub use vla::{ModelInput, PrefixCache, VlaModel};
