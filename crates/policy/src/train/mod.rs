//! Training: the losses (paper eq. 11), the loop shared by `pretrain` and `finetune`, and AdamW
//! with global-norm clipping.

pub mod loss;
pub mod optim;
pub mod trainer;

pub use trainer::*;
