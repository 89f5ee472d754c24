use super::*;
use crate::util::rng::SeededRng;

fn rand(rng: &mut SeededRng, n: usize) -> Vec<f32> {
    (0..n).map(|_| rng.uniform() * 2.0 - 1.0).collect()
}

/// The stacked factors `b: [k r, d_out]` as `k` slices.
fn factors(d: DeltaDims, b: &[f32]) -> Vec<&[f32]> {
    b.chunks_exact(d.rank * d.d_out).collect()
}

fn inputs<'a>(x: &'a [f32], a: &'a [f32], b: &'a [&'a [f32]], c: &'a [f32]) -> DeltaInputs<'a> {
    DeltaInputs { x, a, b, c }
}

/// A tiny case, and one that runs every tile shape of `small_gemm` (4-row and 1-row tiles, 32-,
/// 16- and 1-column tiles) with three factors.
fn all_dims() -> [DeltaDims; 2] {
    [
        DeltaDims {
            batch: 3,
            tokens: 4,
            d_in: 5,
            rank: 2,
            terms: 4,
            d_out: 6,
        },
        DeltaDims {
            batch: 2,
            tokens: 6,
            d_in: 7,
            rank: 5,
            terms: 3,
            d_out: 51,
        },
    ]
}

/// `out[row] = x[row] A B_t(s)` with `B_t = Σ_j c[s, j] B_j` materialised.
fn reference(d: DeltaDims, x: &[f32], a: &[f32], b: &[f32], c: &[f32]) -> Vec<f32> {
    let (r, k) = (d.rank, d.terms);
    let mut out = vec![0.0f32; d.batch * d.tokens * d.d_out];
    for row in 0..d.batch * d.tokens {
        let s = row / d.tokens;
        for o in 0..d.d_out {
            let mut acc = 0.0;
            for q in 0..r {
                let h: f32 = (0..d.d_in)
                    .map(|i| x[row * d.d_in + i] * a[i * r + q])
                    .sum();
                let bt: f32 = (0..k)
                    .map(|j| c[s * k + j] * b[(j * r + q) * d.d_out + o])
                    .sum();
                acc += h * bt;
            }
            out[row * d.d_out + o] = acc;
        }
    }
    out
}

#[test]
fn forward_matches_the_materialised_left_factor() {
    all_dims().into_iter().for_each(forward_case);
}

fn forward_case(d: DeltaDims) {
    let mut rng = SeededRng::new(7);
    let n = d.batch * d.tokens;
    let x = rand(&mut rng, n * d.d_in);
    let a = rand(&mut rng, d.d_in * d.rank);
    let b = rand(&mut rng, d.terms * d.rank * d.d_out);
    let c = rand(&mut rng, d.batch * d.terms);
    let (out, _) = forward(d, inputs(&x, &a, &factors(d, &b), &c), false);
    for (u, v) in out.iter().zip(reference(d, &x, &a, &b, &c)) {
        assert!((u - v).abs() < 1e-5, "{u} vs {v}");
    }
}

#[test]
fn backward_matches_finite_differences() {
    all_dims().into_iter().for_each(backward_case);
}

fn backward_case(d: DeltaDims) {
    // The output is linear in each input separately, so a central difference is exact up to
    // rounding for any step.
    let mut rng = SeededRng::new(11);
    let n = d.batch * d.tokens;
    let x = rand(&mut rng, n * d.d_in);
    let a = rand(&mut rng, d.d_in * d.rank);
    let b = rand(&mut rng, d.terms * d.rank * d.d_out);
    let c = rand(&mut rng, d.batch * d.terms);
    let dout = rand(&mut rng, n * d.d_out);
    let bs = factors(d, &b);
    let (_, tape) = forward(d, inputs(&x, &a, &bs, &c), true);
    let g = backward(d, &tape.unwrap(), inputs(&x, &a, &bs, &c), &dout, [true; 4]);
    let loss = |x: &[f32], a: &[f32], b: &[f32], c: &[f32]| -> f64 {
        forward(d, inputs(x, a, &factors(d, b), c), false)
            .0
            .iter()
            .zip(&dout)
            .map(|(o, g)| (*o as f64) * (*g as f64))
            .sum()
    };
    let check = |name: &str, which: usize, got: &[f32]| {
        let mut ins = [x.clone(), a.clone(), b.clone(), c.clone()];
        for i in 0..got.len() {
            let base = ins[which][i];
            ins[which][i] = base + 0.5;
            let up = loss(&ins[0], &ins[1], &ins[2], &ins[3]);
            ins[which][i] = base - 0.5;
            let down = loss(&ins[0], &ins[1], &ins[2], &ins[3]);
            ins[which][i] = base;
            let fd = (up - down) as f32;
            assert!(
                (fd - got[i]).abs() < 1e-4 * (1.0 + fd.abs()),
                "{name}[{i}]: {} vs {fd}",
                got[i]
            );
        }
    };
    check("x", 0, g.x.as_ref().unwrap());
    check("A", 1, g.a.as_ref().unwrap());
    check("B", 2, g.b.as_ref().unwrap());
    check("c", 3, g.c.as_ref().unwrap());
    // Only what is asked for.
    let (_, tape) = forward(d, inputs(&x, &a, &bs, &c), true);
    let some = backward(
        d,
        &tape.unwrap(),
        inputs(&x, &a, &bs, &c),
        &dout,
        [false, false, true, false],
    );
    assert!(some.x.is_none() && some.a.is_none() && some.c.is_none());
    assert_eq!(some.b, g.b);
}

#[test]
fn per_sample_and_stacked_kernels_agree() {
    // The model's expert shapes (32 samples x 10 tokens, 64 -> 128, rank 16, four factors).
    let d = DeltaDims {
        batch: 32,
        tokens: 10,
        d_in: 64,
        rank: 16,
        terms: 4,
        d_out: 128,
    };
    let mut rng = SeededRng::new(13);
    let n = d.batch * d.tokens;
    let x = rand(&mut rng, n * d.d_in);
    let a = rand(&mut rng, d.d_in * d.rank);
    let b = rand(&mut rng, d.terms * d.rank * d.d_out);
    let c = rand(&mut rng, d.batch * d.terms);
    let dout = rand(&mut rng, n * d.d_out);
    let bs = factors(d, &b);
    let run = |mode: KernelMode| {
        set_mode(mode);
        let (out, tape) = forward(d, inputs(&x, &a, &bs, &c), true);
        let g = backward(d, &tape.unwrap(), inputs(&x, &a, &bs, &c), &dout, [true; 4]);
        set_mode(KernelMode::PerSample);
        [out, g.x.unwrap(), g.a.unwrap(), g.b.unwrap(), g.c.unwrap()]
    };
    let per_sample = run(KernelMode::PerSample);
    assert_eq!(per_sample, run(KernelMode::PerSample), "not repeatable");
    for (name, (u, v)) in ["out", "dx", "dA", "dB", "dc"]
        .iter()
        .zip(per_sample.iter().zip(run(KernelMode::Stacked)))
    {
        let scale = v.iter().fold(0.0f32, |m, q| m.max(q.abs()));
        for (p, q) in u.iter().zip(&v) {
            assert!((p - q).abs() <= 1e-5 * scale, "{name}: {p} vs {q}");
        }
    }
}
