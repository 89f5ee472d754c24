//! Adapter method names and their switches.

use serde::{Deserialize, Serialize};

/// Adapter method of the action expert. The prefix side gets plain LoRA for the PhaseLoRA family,
/// LoRA and high-rank LoRA, and the same method for the DoRA / LoRA-MoE / LoRA-SP baselines
/// (see [`AdapterKind::prefix_kind`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AdapterKind {
    /// Static LoRA, `ΔW = (α/r) B A`.
    Lora,
    /// LoRA with ranks raised until trainable parameters match `phaselora` within 1 %.
    HighrankLora,
    /// Weight-decomposed LoRA (magnitude × column-normalised `W + BA`), parameter-matched.
    Dora,
    /// Mixture of LoRA experts with a learned per-token gate, parameter-matched.
    LoraMoe,
    /// Spectral LoRA with input-dependent singular values, parameter-matched.
    LoraSp,
    /// PhaseLoRA, `B_t = B0 + P̂ B_P + Ê B_E + P̂Ê B_PE` (the method).
    Phaselora,
    /// Ablation: P̂, Ê ~ U(0, 1), seeded, at train and eval (no router).
    RandomDescriptors,
    /// Ablation: `ΔW_t = g_t B A`, `g_t = exp(a_P P̂ + a_E Ê + a_PE P̂Ê)`.
    ScalarGate,
    /// Ablation: PhaseLoRA without router supervision.
    NoProxy,
    /// Ablation: only the P descriptor.
    POnly,
    /// Ablation: only the E descriptor.
    EOnly,
    /// Ablation: no interaction term `B_PE`.
    NoPe,
}

impl AdapterKind {
    /// Every method, in Table-1 order followed by the ablations.
    pub const ALL: [AdapterKind; 12] = [
        AdapterKind::Lora,
        AdapterKind::HighrankLora,
        AdapterKind::Dora,
        AdapterKind::LoraMoe,
        AdapterKind::LoraSp,
        AdapterKind::Phaselora,
        AdapterKind::RandomDescriptors,
        AdapterKind::ScalarGate,
        AdapterKind::NoProxy,
        AdapterKind::POnly,
        AdapterKind::EOnly,
        AdapterKind::NoPe,
    ];

    /// Name used in configs and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            AdapterKind::Lora => "lora",
            AdapterKind::HighrankLora => "highrank_lora",
            AdapterKind::Dora => "dora",
            AdapterKind::LoraMoe => "lora_moe",
            AdapterKind::LoraSp => "lora_sp",
            AdapterKind::Phaselora => "phaselora",
            AdapterKind::RandomDescriptors => "random_descriptors",
            AdapterKind::ScalarGate => "scalar_gate",
            AdapterKind::NoProxy => "no_proxy",
            AdapterKind::POnly => "p_only",
            AdapterKind::EOnly => "e_only",
            AdapterKind::NoPe => "no_pe",
        }
    }

    /// Parses a name.
    pub fn parse(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|k| k.name() == name)
    }

    /// Whether the action expert uses the PhaseLoRA layer.
    pub fn is_phaselora_family(self) -> bool {
        matches!(
            self,
            AdapterKind::Phaselora
                | AdapterKind::RandomDescriptors
                | AdapterKind::NoProxy
                | AdapterKind::POnly
                | AdapterKind::EOnly
                | AdapterKind::NoPe
        )
    }

    /// Whether a learned router predicts (P̂, Ê).
    pub fn has_router(self) -> bool {
        (self.is_phaselora_family() && self != AdapterKind::RandomDescriptors)
            || self == AdapterKind::ScalarGate
    }

    /// Whether the router is supervised by the weak targets.
    pub fn router_supervised(self) -> bool {
        self.has_router() && self != AdapterKind::NoProxy
    }

    /// Whether ranks are raised to match `phaselora`'s trainable parameters.
    pub fn parameter_matched(self) -> bool {
        matches!(
            self,
            AdapterKind::HighrankLora
                | AdapterKind::Dora
                | AdapterKind::LoraMoe
                | AdapterKind::LoraSp
        )
    }

    /// Whether this is a baseline that replaces LoRA on both sides when
    /// `baseline_on_prefix` is set (DoRA, LoRA-MoE, LoRA-SP; paper App. "Baseline fairness":
    /// every PEFT method is applied to the same modules).
    pub fn is_structured_baseline(self) -> bool {
        matches!(
            self,
            AdapterKind::Dora | AdapterKind::LoraMoe | AdapterKind::LoraSp
        )
    }

    /// The prefix-side (VLM) method: the baseline itself for DoRA / LoRA-MoE / LoRA-SP when
    /// `baseline_on_prefix`, plain LoRA otherwise (PhaseLoRA-family methods keep plain LoRA on the
    /// prefix, as the paper's VLM-side LoRA "remains standard and time-invariant").
    pub fn prefix_kind(self, baseline_on_prefix: bool) -> AdapterKind {
        if baseline_on_prefix && self.is_structured_baseline() {
            self
        } else {
            AdapterKind::Lora
        }
    }

    /// Which of `(B_P, B_E, B_PE)` exist, for the PhaseLoRA family with paper-style ablations.
    pub fn phase_terms(self, reference_route_modes: bool) -> [bool; 3] {
        if reference_route_modes {
            return [true; 3];
        }
        match self {
            AdapterKind::POnly => [true, false, false],
            AdapterKind::EOnly => [false, true, false],
            AdapterKind::NoPe => [true, true, false],
            _ => [true, true, true],
        }
    }

    /// Coefficients `(c_P, c_E, c_PE)` of `B_P, B_E, B_PE` for descriptors `(p, e)`.
    ///
    /// Paper-style ablations drop the unused terms (their B is not allocated). With
    /// `reference_route_modes` the public code's route modes are used instead: P-only
    /// `(p, 1, p)`, E-only `(1, e, e)`, no-PE `(p, e, 1)`.
    pub fn route_coefficients(self, p: f32, e: f32, reference_route_modes: bool) -> [f32; 3] {
        match (self, reference_route_modes) {
            (AdapterKind::POnly, true) => [p, 1.0, p],
            (AdapterKind::EOnly, true) => [1.0, e, e],
            (AdapterKind::NoPe, true) => [p, e, 1.0],
            (AdapterKind::POnly, false) => [p, 0.0, 0.0],
            (AdapterKind::EOnly, false) => [0.0, e, 0.0],
            (AdapterKind::NoPe, false) => [p, e, 0.0],
            _ => [p, e, p * e],
        }
    }
}

impl std::fmt::Display for AdapterKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}
