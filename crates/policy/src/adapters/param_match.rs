//! Trainable-parameter counting and rank matching ("High-rank LoRA … chosen to approximately
//! match PhaseLoRA's trainable-parameter budget", paper Sec. 4.1).

use super::{
    AdapterKind, AdapterSettings, ResolvedRanks, dora::DoraAdapter, lora::LoraAdapter,
    lora_sp::SpAdapter, moe::MoeAdapter, phaselora::PhaseLoraAdapter,
    scalar_gate::ScalarGateAdapter,
};

/// Adapter parameters of one layer with method `kind` at `rank`.
pub fn layer_count(
    kind: AdapterKind,
    s: &AdapterSettings,
    d_in: usize,
    d_out: usize,
    rank: usize,
) -> usize {
    match kind {
        AdapterKind::Lora | AdapterKind::HighrankLora => LoraAdapter::count(d_in, d_out, rank),
        AdapterKind::ScalarGate => ScalarGateAdapter::count(d_in, d_out, rank),
        AdapterKind::Dora => DoraAdapter::count(d_in, d_out, rank),
        AdapterKind::LoraMoe => MoeAdapter::count(d_in, d_out, s.moe_experts, rank),
        AdapterKind::LoraSp => SpAdapter::count(d_in, d_out, rank, s.sp_hidden),
        k => PhaseLoraAdapter::count(d_in, d_out, rank, k.phase_terms(s.reference_route_modes)),
    }
}

/// Total trainable parameters of a fine-tuned model: prefix adapters (plain LoRA, or the baseline
/// itself, see [`AdapterKind::prefix_kind`]) + expert adapters + router.
pub fn trainable_count(
    kind: AdapterKind,
    s: &AdapterSettings,
    ranks: ResolvedRanks,
    prefix: &[(usize, usize)],
    expert: &[(usize, usize)],
    router_params: usize,
) -> usize {
    let pk = kind.prefix_kind(s.baseline_on_prefix);
    let p: usize = prefix
        .iter()
        .map(|&(i, o)| layer_count(pk, s, i, o, ranks.vlm))
        .sum();
    let e: usize = expert
        .iter()
        .map(|&(i, o)| layer_count(kind, s, i, o, ranks.expert))
        .sum();
    p + e + if kind.has_router() { router_params } else { 0 }
}

/// Ranks for `kind`: the configured ones, or for parameter-matched methods the pair
/// `(vlm, expert)` (each searched over `1..=8×` its configured rank) whose trainable total is
/// within 1 % of `phaselora` at the configured ranks while scaling both ranks as uniformly as
/// possible (the paper's High-rank LoRA raises 48/96 to 80/160); if no pair is within 1 %, the
/// closest total wins.
pub fn resolve_ranks(
    s: &AdapterSettings,
    prefix: &[(usize, usize)],
    expert: &[(usize, usize)],
    router_params: usize,
) -> ResolvedRanks {
    let base = ResolvedRanks {
        vlm: s.vlm_rank,
        expert: s.expert_rank,
    };
    if !s.kind.parameter_matched() {
        return base;
    }
    let target = trainable_count(
        AdapterKind::Phaselora,
        s,
        base,
        prefix,
        expert,
        router_params,
    ) as f64;
    // Effective ranks (LoRA-MoE: all experts together) for the uniform-scaling criterion.
    let moe = |k: AdapterKind, r: usize| if k == AdapterKind::LoraMoe { r * s.moe_experts } else { r } as f64;
    let eff = |er: usize| moe(s.kind, er);
    let eff_vlm = |vr: usize| moe(s.kind.prefix_kind(s.baseline_on_prefix), vr);
    let mut best_close: Option<(f64, f64, ResolvedRanks)> = None;
    let mut best_any = (f64::MAX, base);
    for vlm in 1..=8 * s.vlm_rank.max(1) {
        for er in 1..=8 * s.expert_rank.max(1) {
            let r = ResolvedRanks { vlm, expert: er };
            let rel = (trainable_count(s.kind, s, r, prefix, expert, router_params) as f64
                - target)
                .abs()
                / target;
            if rel < best_any.0 {
                best_any = (rel, r);
            }
            if rel <= 0.01 {
                let skew = ((eff_vlm(vlm) / s.vlm_rank as f64).ln()
                    - (eff(er) / s.expert_rank as f64).ln())
                .abs();
                if best_close.is_none_or(|(bs, brel, _)| {
                    skew < bs - 1e-12 || ((skew - bs).abs() <= 1e-12 && rel < brel)
                }) {
                    best_close = Some((skew, rel, r));
                }
            }
        }
    }
    best_close.map(|(_, _, r)| r).unwrap_or(best_any.1)
}
