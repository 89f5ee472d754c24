//! The mini-VLA policy network, its configuration and flow matching.

pub mod config;
pub mod descriptors;
pub mod flow;
pub mod layers;
pub mod stem;
pub mod vla;

pub use config::PolicyConfig;
pub use vla::{ModelInput, PrefixCache, VlaModel};
