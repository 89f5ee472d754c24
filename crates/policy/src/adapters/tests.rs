//! Adapter tests: exact LoRA equivalence, rank bound, update direction.
use super::*;
use crate::util::model_io::host_vec;
use burn::tensor::TensorData;

fn dev() -> Device {
    Device::flex()
}

/// Row-echelon rank of a host matrix (f64 Gaussian elimination with partial pivoting).
fn numerical_rank(m: &[f32], rows: usize, cols: usize, tol: f64) -> usize {
    let mut a: Vec<f64> = m.iter().map(|&v| v as f64).collect();
    let mut rank = 0;
    for c in 0..cols {
        let (mut best, mut piv) = (0.0, usize::MAX);
        for r in rank..rows {
            if a[r * cols + c].abs() > best {
                best = a[r * cols + c].abs();
                piv = r;
            }
        }
        if piv == usize::MAX || best < tol {
            continue;
        }
        for k in 0..cols {
            a.swap(rank * cols + k, piv * cols + k);
        }
        for r in 0..rows {
            if r != rank {
                let f = a[r * cols + c] / a[rank * cols + c];
                for k in 0..cols {
                    a[r * cols + k] -= f * a[rank * cols + k];
                }
            }
        }
        rank += 1;
    }
    rank
}

fn route(kind: AdapterKind, p: &[f32], e: &[f32]) -> Route {
    let b = p.len();
    Route::new(
        kind,
        Tensor::from_data(TensorData::new(p.to_vec(), [b]), &dev()),
        Tensor::from_data(TensorData::new(e.to_vec(), [b]), &dev()),
        false,
    )
}

#[test]
fn phaselora_with_zero_descriptor_factors_equals_lora_exactly() {
    // A small layer and the `small` preset's expert shapes (rank 16, 64 -> 128 and 128 -> 64).
    for (d_in, d_out, r, scale) in [(24, 40, 4, 0.5), (64, 128, 16, 1.0), (128, 64, 16, 1.0)] {
        zero_factors_equal_lora(d_in, d_out, r, scale);
    }
}

fn zero_factors_equal_lora(d_in: usize, d_out: usize, r: usize, scale: f32) {
    let mut rng = SeededRng::new(3);
    let mut base_l = AdaptedLinear::new(d_in, d_out, &mut rng, &dev());
    let mut base_p = AdaptedLinear {
        weight: Param::from_tensor(base_l.weight.val()),
        adapter: None,
    };
    let a = rng.normal_tensor([d_in, r], 0.3, &dev());
    let b0 = rng.normal_tensor([r, d_out], 0.3, &dev());
    base_l.adapter = Some(Adapter::Lora(lora::LoraAdapter {
        lora_a: Param::from_tensor(a.clone()),
        lora_b: Param::from_tensor(b0.clone()),
        scale,
    }));
    let mut ph = phaselora::PhaseLoraAdapter::new(
        d_in,
        d_out,
        r,
        scale * r as f32,
        0.01,
        [true; 3],
        &mut rng,
        &dev(),
    );
    ph.lora_a = Param::from_tensor(a);
    ph.lora_b0 = Param::from_tensor(b0);
    base_p.adapter = Some(Adapter::PhaseLora(ph));
    let x = rng.normal_tensor([32, 10, d_in], 1.0, &dev());
    let y_l = host_vec(base_l.forward(x.clone(), &mut AdapterCtx::plain(true)));
    for (p, e) in [(0.0, 0.0), (0.3, 0.9), (1.0, 1.0), (0.77, 0.01)] {
        let mut ctx = AdapterCtx {
            route: Some(route(
                AdapterKind::Phaselora,
                &[p, 0.5, 1.0 - p].repeat(11)[..32],
                &[e, 0.2, e].repeat(11)[..32],
            )),
            inference: true,
            aux: None,
            aux_layers: 0,
        };
        let y_p = host_vec(base_p.forward(x.clone(), &mut ctx));
        assert_eq!(
            y_l, y_p,
            "PhaseLoRA with zero B_P/B_E/B_PE must equal LoRA bit for bit (p={p}, e={e})"
        );
    }
    // Non-tautology: a non-zero B_P changes the output.
    if let Some(Adapter::PhaseLora(ph)) = &mut base_p.adapter {
        ph.lora_bp = Some(Param::from_tensor(rng.normal_tensor(
            [r, d_out],
            0.3,
            &dev(),
        )));
    }
    let mut ctx = AdapterCtx {
        route: Some(route(AdapterKind::Phaselora, &[0.5; 32], &[0.5; 32])),
        inference: true,
        aux: None,
        aux_layers: 0,
    };
    assert_ne!(y_l, host_vec(base_p.forward(x, &mut ctx)));
}

#[test]
fn materialised_update_has_rank_at_most_r() {
    let mut rng = SeededRng::new(5);
    let (d_in, d_out, r) = (20, 16, 3);
    let mut ph = phaselora::PhaseLoraAdapter::new(
        d_in,
        d_out,
        r,
        r as f32,
        0.5,
        [true; 3],
        &mut rng,
        &dev(),
    );
    ph.lora_b0 = Param::from_tensor(rng.normal_tensor([r, d_out], 1.0, &dev()));
    ph.lora_bp = Some(Param::from_tensor(rng.normal_tensor(
        [r, d_out],
        1.0,
        &dev(),
    )));
    ph.lora_be = Some(Param::from_tensor(rng.normal_tensor(
        [r, d_out],
        1.0,
        &dev(),
    )));
    ph.lora_bpe = Some(Param::from_tensor(rng.normal_tensor(
        [r, d_out],
        1.0,
        &dev(),
    )));
    for (p, e) in [(0.1, 0.9), (0.5, 0.5), (1.0, 0.0)] {
        let bt = ph.left_factor(AdapterKind::Phaselora.route_coefficients(p, e, false));
        let dw = host_vec(ph.lora_a.val().matmul(bt)); // [d_in, d_out]
        assert_eq!(numerical_rank(&dw, d_in, d_out, 1e-4), r);
    }
    // Across descriptor values the stacked updates span more than r dimensions (direction changes).
    let b1 = host_vec(ph.lora_a.val().matmul(ph.left_factor([0.0, 0.0, 0.0])));
    let b2 = host_vec(ph.lora_a.val().matmul(ph.left_factor([1.0, 1.0, 1.0])));
    let stacked: Vec<f32> = b1.iter().chain(&b2).copied().collect();
    assert!(numerical_rank(&stacked, 2 * d_in, d_out, 1e-4) >= r);
}

#[test]
fn scalar_gate_never_changes_direction_but_phaselora_does() {
    use crate::analysis::update_direction::direction_distance;
    let mut rng = SeededRng::new(9);
    let (d_in, d_out, r) = (12, 10, 4);
    let a = rng.normal_tensor([d_in, r], 1.0, &dev());
    let b = rng.normal_tensor([r, d_out], 1.0, &dev());
    let coef = [0.7f32, -1.3, 0.4];
    let g = |p: f32, e: f32| (coef[0] * p + coef[1] * e + coef[2] * p * e).exp();
    let bp = rng.normal_tensor([r, d_out], 1.0, &dev());
    let be = rng.normal_tensor([r, d_out], 1.0, &dev());
    let bpe = rng.normal_tensor([r, d_out], 1.0, &dev());
    let pairs = [
        ((0.0, 0.0), (1.0, 1.0)),
        ((0.2, 0.9), (0.8, 0.1)),
        ((0.5, 0.5), (0.51, 0.5)),
    ];
    for ((p1, e1), (p2, e2)) in pairs {
        let d = direction_distance(
            &a,
            &b.clone().mul_scalar(g(p1, e1)),
            &b.clone().mul_scalar(g(p2, e2)),
        );
        assert!(d.abs() < 1e-6, "scalar gate d_t = {d}");
        let bt = |p: f32, e: f32| {
            b.clone()
                + bp.clone().mul_scalar(p)
                + be.clone().mul_scalar(e)
                + bpe.clone().mul_scalar(p * e)
        };
        let dp = direction_distance(&a, &bt(p1, e1), &bt(p2, e2));
        assert!(dp > 1e-5, "phaselora d_t = {dp} should be positive");
    }
    // The Gram form equals the materialised Frobenius inner product.
    let (bt, bs) = (b.clone() + bp.clone(), b.clone() + be.clone());
    let inner = crate::analysis::update_direction::update_inner(&a, &bt, &bs);
    let direct = host_vec(a.clone().matmul(bt).mul(a.matmul(bs)).sum())[0];
    assert!(
        (inner - direct).abs() <= 1e-3 * direct.abs().max(1.0),
        "{inner} vs {direct}"
    );
}
