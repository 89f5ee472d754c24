//! Training: the configuration, the losses (paper eq. 11), the loop shared by `pretrain` and
//! `finetune`, and AdamW with global-norm clipping. `config` ← `loss` ← `trainer`; `optim` stands
//! alone.

pub mod config;
pub mod loss;
pub mod optim;
pub mod trainer;

pub use config::{AuxReduction, FlowNorm, TrainConfig};
pub use loss::{LossParts, bce_with_logits, compute_loss, descriptor_regulariser, huber};
pub use trainer::{StepMetrics, TrainState, Trainer};
