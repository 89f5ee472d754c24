use super::*;
use crate::util::rng::SeededRng;

fn rand(rng: &mut SeededRng, n: usize) -> Vec<f32> {
    (0..n).map(|_| rng.uniform() * 2.0 - 1.0).collect()
}

fn inputs<'a>(x: &'a [f32], a: &'a [f32], b: &'a [f32], c: &'a [f32]) -> DeltaInputs<'a> {
    DeltaInputs { x, a, b, c }
}

fn dims() -> DeltaDims {
    DeltaDims {
        batch: 3,
        tokens: 4,
        d_in: 5,
        rank: 2,
        terms: 4,
        d_out: 6,
    }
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
    let d = dims();
    let mut rng = SeededRng::new(7);
    let n = d.batch * d.tokens;
    let x = rand(&mut rng, n * d.d_in);
    let a = rand(&mut rng, d.d_in * d.rank);
    let b = rand(&mut rng, d.terms * d.rank * d.d_out);
    let c = rand(&mut rng, d.batch * d.terms);
    let (out, _) = forward(d, inputs(&x, &a, &b, &c), false);
    for (u, v) in out.iter().zip(reference(d, &x, &a, &b, &c)) {
        assert!((u - v).abs() < 1e-5, "{u} vs {v}");
    }
}

#[test]
fn backward_matches_finite_differences() {
    // The output is linear in each input separately, so a central difference is exact up to
    // rounding for any step.
    let d = dims();
    let mut rng = SeededRng::new(11);
    let n = d.batch * d.tokens;
    let x = rand(&mut rng, n * d.d_in);
    let a = rand(&mut rng, d.d_in * d.rank);
    let b = rand(&mut rng, d.terms * d.rank * d.d_out);
    let c = rand(&mut rng, d.batch * d.terms);
    let dout = rand(&mut rng, n * d.d_out);
    let (_, tape) = forward(d, inputs(&x, &a, &b, &c), true);
    let g = backward(d, &tape.unwrap(), inputs(&x, &a, &b, &c), &dout, [true; 4]);
    let loss = |x: &[f32], a: &[f32], b: &[f32], c: &[f32]| -> f64 {
        forward(d, inputs(x, a, b, c), false)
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
    let (_, tape) = forward(d, inputs(&x, &a, &b, &c), true);
    let some = backward(
        d,
        &tape.unwrap(),
        inputs(&x, &a, &b, &c),
        &dout,
        [false, false, true, false],
    );
    assert!(some.x.is_none() && some.a.is_none() && some.c.is_none());
    assert_eq!(some.b, g.b);
}
