//! PhaseLoRA policy (work in progress).
