//! Training hyper-parameters (paper App. A.6 defaults where the paper states them).

use crate::train::optim::AdamWSettings;
use serde::{Deserialize, Serialize};

/// Training hyper-parameters.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct TrainConfig {
    /// Batch size (paper 32).
    pub batch_size: usize,
    /// Optimizer steps.
    pub steps: usize,
    /// Peak learning rate (paper 5e-5 for fine-tuning).
    pub lr: f64,
    /// Linear warmup steps.
    pub warmup: usize,
    /// Seed of batch sampling, augmentation, noise, dropout.
    pub seed: u64,
    /// AdamW settings.
    pub adamw: AdamWSettings,
    /// Weight of the P Huber loss (0.5).
    pub p_loss_weight: f32,
    /// Weight of the E BCE loss (0.2).
    pub e_loss_weight: f32,
    /// Huber δ (0.1).
    pub huber_delta: f32,
    /// Weight of the descriptor-factor L2 regulariser (1e-5; 0 = public code).
    pub reg_weight: f32,
    /// Image augmentation on/off.
    pub augment: bool,
}

impl Default for TrainConfig {
    fn default() -> Self {
        Self {
            batch_size: 32,
            steps: 1000,
            lr: 5e-5,
            warmup: 100,
            seed: 0,
            adamw: AdamWSettings::default(),
            p_loss_weight: 0.5,
            e_loss_weight: 0.2,
            huber_delta: 0.1,
            reg_weight: 1e-5,
            augment: true,
        }
    }
}
