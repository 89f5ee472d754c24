//! Tests of the fused GRU kernel: gradients against finite differences, the fast `exp`.

use super::*;

fn lcg(seed: &mut u64) -> f32 {
    *seed = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    ((*seed >> 40) as f32 / (1u64 << 24) as f32) * 2.0 - 1.0
}

fn rand_vec(n: usize, scale: f32, seed: &mut u64) -> Vec<f32> {
    (0..n).map(|_| lcg(seed) * scale).collect()
}

/// Loss `Σ c ⊙ h_T` for a fixed random `c`, in f64 for finite differences.
fn loss(d: GruDims, gx: &[f32], w: &[f32], bias: &[f32], c: &[f32]) -> f64 {
    let (h, _) = forward(d, gx, w, bias, false);
    h.iter()
        .zip(c)
        .map(|(a, b)| (*a as f64) * (*b as f64))
        .sum()
}

#[test]
fn backward_matches_finite_differences() {
    // Two batch chunks, the second partial.
    let d = GruDims {
        batch: CHUNK + 2,
        steps: 5,
        hidden: 4,
    };
    let g = 3 * d.hidden;
    let mut s = 7u64;
    let gx = rand_vec(d.batch * d.steps * g, 1.5, &mut s);
    let w = rand_vec(d.hidden * g, 0.8, &mut s);
    let bias = rand_vec(g, 0.5, &mut s);
    let c = rand_vec(d.batch * d.hidden, 1.0, &mut s);
    let (_, tape) = forward(d, &gx, &w, &bias, true);
    let grads = backward(d, &tape.unwrap(), &w, &c);
    let eps = 1e-2f32;
    let check = |name: &str, base: &[f32], analytic: &[f32], f: &dyn Fn(&[f32]) -> f64| {
        for i in 0..base.len() {
            let mut p = base.to_vec();
            p[i] += eps;
            let lp = f(&p);
            p[i] -= 2.0 * eps;
            let lm = f(&p);
            let num = (lp - lm) / (2.0 * eps as f64);
            let err = (num - analytic[i] as f64).abs();
            assert!(
                err < 2e-3 * (1.0 + num.abs()),
                "{name}[{i}]: numeric {num} vs analytic {}",
                analytic[i]
            );
        }
    };
    check("gx", &gx, &grads.gx, &|p| loss(d, p, &w, &bias, &c));
    check("w_h", &w, &grads.w_h, &|p| loss(d, &gx, p, &bias, &c));
    check("b_h", &bias, &grads.b_h, &|p| loss(d, &gx, &w, p, &c));
}

#[test]
fn exp_approx_is_accurate() {
    let mut worst = 0.0f64;
    for i in -86_900..=87_900 {
        let x = i as f32 * 1e-3;
        let (a, e) = (exp_approx(x) as f64, (x as f64).exp());
        worst = worst.max((a - e).abs() / e);
    }
    assert!(worst < 5e-7, "worst relative error {worst}");
    assert!(exp_approx(-1e4) >= 0.0 && exp_approx(-1e4) < 1e-37);
    assert!(exp_approx(1e4).is_finite());
    assert_eq!(sigmoid(1e4), 1.0);
    assert!((0.0..1e-37).contains(&sigmoid(-1e4)));
    assert!((tanh(0.3) - 0.3f32.tanh()).abs() < 1e-6);
}

#[test]
fn empty_sequence_is_zero_state() {
    let d = GruDims {
        batch: 2,
        steps: 0,
        hidden: 3,
    };
    let (h, _) = forward(d, &[], &[0.0; 27], &[0.0; 9], false);
    assert_eq!(h, vec![0.0; 6]);
}
