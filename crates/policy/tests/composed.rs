//! The composed-op path (what `cuda` / `wgpu` run) against the fused CPU kernels, on the whole
//! model: the same fine-tuning loss and every trainable gradient, computed once with the fused
//! PhaseLoRA and router ops and once with `kernels::with_composed_ops` on the CPU.

mod common;
use burn::module::Module;
use burn::tensor::Device;
use common::*;
use phaselora_policy::adapters::AdapterKind;
use phaselora_policy::kernels::{fused_op_calls, with_composed_ops};
use phaselora_policy::model::VlaModel;
use phaselora_policy::train::compute_loss;
use phaselora_policy::train::optim::collect_grads;
use phaselora_policy::util::model_io::{PathMapper, host_vec, is_adapter_path, set_trainable};
use phaselora_policy::util::rng::SeededRng;
use std::collections::BTreeMap;

/// `(loss, flow, p, e, gradients)` of one fine-tuning loss evaluation.
type Eval = (f32, f32, f32, f32, BTreeMap<String, Vec<f32>>);

fn eval(kind: AdapterKind, composed: bool) -> Eval {
    let (_d, set) = synth(&format!("composed_{kind}_{composed}"), 4, 12);
    let dev = Device::flex().autodiff();
    let mut cfg = with_adapter(&tiny(&set), kind);
    cfg.router_state_input = true;
    let base = VlaModel::new(&tiny(&set), 1, &dev);
    // Non-zero B factors and adaRMS modulation, so every path carries signal.
    let model = set_trainable(base.attach_adapters(&cfg, 3, &dev), is_adapter_path)
        .map(&mut PathMapper::new(Randomise(SeededRng::new(4))));
    let idx: Vec<(usize, usize)> = (0..6).map(|i| set.index[i * 5]).collect();
    let batch = set.batch(&cfg, &idx, None, &dev).unwrap();
    let run = || {
        let calls = fused_op_calls();
        let parts = compute_loss(&model, &cfg, &tc(1, 1e-3), &batch, &mut SeededRng::new(2));
        let s = |t: Option<burn::tensor::Tensor<1>>| t.map(|t| host_vec(t)[0]).unwrap_or(0.0);
        let grads = collect_grads(&model, &parts.total.backward())
            .into_iter()
            .map(|(p, g)| (p, host_vec(g)))
            .collect();
        let fused_calls = fused_op_calls() - calls;
        assert_eq!(
            fused_calls > 0,
            !composed,
            "{kind}: {fused_calls} fused ops ran"
        );
        (
            host_vec(parts.total)[0],
            host_vec(parts.flow)[0],
            s(parts.p),
            s(parts.e),
            grads,
        )
    };
    if composed {
        with_composed_ops(run)
    } else {
        run()
    }
}

fn close(a: f32, b: f32, what: &str) {
    let tol = 2e-5 * (1.0 + a.abs().max(b.abs()));
    assert!((a - b).abs() <= tol, "{what}: fused {a} vs composed {b}");
}

fn check(kind: AdapterKind) {
    let fused = eval(kind, false);
    let composed = eval(kind, true);
    close(fused.0, composed.0, "loss");
    close(fused.1, composed.1, "flow loss");
    close(fused.2, composed.2, "P loss");
    close(fused.3, composed.3, "E loss");
    assert_eq!(
        fused.4.keys().collect::<Vec<_>>(),
        composed.4.keys().collect::<Vec<_>>(),
        "{kind}: different parameters got gradients"
    );
    assert!(
        fused.4.keys().any(|p| p.starts_with("router.")),
        "{kind}: no router gradient"
    );
    for (p, g) in &fused.4 {
        let c = &composed.4[p];
        let scale = g.iter().chain(c).fold(0.0f32, |m, v| m.max(v.abs()));
        let diff = g
            .iter()
            .zip(c)
            .fold(0.0f32, |m, (a, b)| m.max((a - b).abs()));
        assert!(
            diff <= 1e-4 * scale + 1e-7,
            "{kind}: gradient of {p} differs by {diff} (scale {scale})"
        );
    }
}

#[test]
fn composed_path_equals_fused_phaselora() {
    check(AdapterKind::Phaselora);
}

#[test]
fn composed_path_equals_fused_p_only_and_scalar_gate() {
    // P-only: the fused op with absent factors; scalar gate: the fused router without the
    // PhaseLoRA op.
    check(AdapterKind::POnly);
    check(AdapterKind::ScalarGate);
}
