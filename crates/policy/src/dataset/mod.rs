//! Demonstration episodes: on-disk format, writer, lazy reader, validation, normalisation
//! statistics, the tokenizer, batching and a synthetic generator.

pub mod format;
pub mod reader;
pub mod stats;
pub mod synth;
pub mod tokenizer;

pub use format::{
    CameraInfo, EpisodeHeader, EpisodeMeta, EpisodeWriter, FORMAT_VERSION, RgbImage, StepRecord,
};
pub use reader::{EpisodeDataset, EpisodeInfo, EpisodeSignals, ValidationReport, validate};
pub use stats::{NormStats, QuantileStats};
pub use synth::{SynthConfig, generate};
pub mod image;
pub mod loader;
pub use loader::{Observation, TrainBatch, TrainingSet, build_input};
