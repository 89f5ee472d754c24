use super::input::*;
use crate::util::rng::SeededRng;

fn rand(rng: &mut SeededRng, n: usize) -> Vec<f32> {
    (0..n).map(|_| rng.uniform() * 2.0 - 1.0).collect()
}

struct Case {
    d: InputDims,
    f: Vec<f32>,
    p: Vec<f32>,
    b_p: Vec<f32>,
    c: Vec<f32>,
    w_i: Vec<f32>,
    b_i: Vec<f32>,
    mask: Vec<f32>,
}

fn case(seed: u64) -> Case {
    let d = InputDims {
        batch: 3,
        steps: 4,
        features: 5,
        hidden: 6,
    };
    let mut rng = SeededRng::new(seed);
    let (n, h, g) = (12, 6, 18);
    // Mostly the keep scale 1/0.9, some dropped entries, and a few other values.
    let mask = (0..n * h)
        .map(|i| match i % 7 {
            0 => 0.0,
            3 if i % 2 == 0 => 0.5,
            _ => 1.0 / 0.9,
        })
        .collect();
    Case {
        d,
        f: rand(&mut rng, n * 5),
        p: rand(&mut rng, 5 * h),
        b_p: rand(&mut rng, h),
        c: rand(&mut rng, 3 * h),
        w_i: rand(&mut rng, h * g),
        b_i: rand(&mut rng, g),
        mask,
    }
}

fn params(c: &Case) -> InputParams<'_> {
    InputParams {
        p: &c.p,
        b_p: &c.b_p,
        c: &c.c,
        w_i: &c.w_i,
        b_i: &c.b_i,
    }
}

/// Dense reference: `x = m ⊙ (f P + b_p + c_s)`, `gx = x W_i + b_i`.
fn dense(c: &Case) -> Vec<f32> {
    let (d, h, g) = (c.d, c.d.hidden, 3 * c.d.hidden);
    let n = d.batch * d.steps;
    let mut out = vec![0.0; n * g];
    for row in 0..n {
        let s = row / d.steps;
        let x: Vec<f32> = (0..h)
            .map(|j| {
                let u: f32 = (0..d.features)
                    .map(|i| c.f[row * d.features + i] * c.p[i * h + j])
                    .sum::<f32>()
                    + c.b_p[j]
                    + c.c[s * h + j];
                c.mask[row * h + j] * u
            })
            .collect();
        for o in 0..g {
            out[row * g + o] = c.b_i[o] + (0..h).map(|j| x[j] * c.w_i[j * g + o]).sum::<f32>();
        }
    }
    out
}

#[test]
fn forward_matches_a_direct_reference() {
    let c = case(3);
    let (got, _) = forward(c.d, &c.f, &params(&c), Some(&c.mask));
    for (a, b) in got.iter().zip(dense(&c)) {
        assert!((a - b).abs() < 1e-5 * (1.0 + b.abs()), "{a} vs {b}");
    }
    // Without dropout.
    let mut c1 = case(4);
    let n = c1.d.batch * c1.d.steps;
    c1.mask = vec![1.0; n * c1.d.hidden];
    let (got, _) = forward(c1.d, &c1.f, &params(&c1), None);
    for (a, b) in got.iter().zip(dense(&c1)) {
        assert!((a - b).abs() < 1e-5 * (1.0 + b.abs()), "{a} vs {b}");
    }
}

#[test]
fn input_backward_matches_finite_differences() {
    // gx is linear in each parameter separately, so a central difference is exact up to rounding.
    let c = case(5);
    let (d, n) = (c.d, c.d.batch * c.d.steps);
    let m = Some(c.mask.as_slice());
    let mut rng = SeededRng::new(9);
    let dgx = rand(&mut rng, n * 3 * d.hidden);
    let (_, tape) = forward(d, &c.f, &params(&c), m);
    let g = backward(d, &c.f, &params(&c), m, &tape, &dgx);
    let loss = |c: &Case| -> f64 {
        forward(d, &c.f, &params(c), m)
            .0
            .iter()
            .zip(&dgx)
            .map(|(a, b)| (*a as f64) * (*b as f64))
            .sum()
    };
    let check = |name: &str, got: &[f32], field: fn(&mut Case) -> &mut Vec<f32>| {
        let mut cc = case(5);
        for (i, &gi) in got.iter().enumerate() {
            let base = field(&mut cc)[i];
            field(&mut cc)[i] = base + 0.5;
            let up = loss(&cc);
            field(&mut cc)[i] = base - 0.5;
            let down = loss(&cc);
            field(&mut cc)[i] = base;
            let fd = (up - down) as f32;
            assert!(
                (fd - gi).abs() < 1e-3 * (1.0 + fd.abs()),
                "{name}[{i}]: {gi} vs {fd}"
            );
        }
    };
    check("P", &g.p, |c| &mut c.p);
    check("b_p", &g.b_p, |c| &mut c.b_p);
    check("c", &g.c, |c| &mut c.c);
    check("W_i", &g.w_i, |c| &mut c.w_i);
    check("b_i", &g.b_i, |c| &mut c.b_i);
}

/// A case with an inverted-dropout mask `{0, 1/0.9}` (every 9th entry dropped) and none.
fn binary_case(seed: u64) -> Case {
    let mut c = case(seed);
    c.mask = (0..c.mask.len())
        .map(|i| if i % 9 == 4 { 0.0 } else { 1.0 / 0.9 })
        .collect();
    c
}

#[test]
fn factored_path_is_taken_only_for_two_valued_masks() {
    use super::input_factored::capture;
    let (c, b) = (case(3), binary_case(3));
    let (n, h) = (12, 6);
    let u = vec![0.5f32; n * h];
    assert!(
        capture(Some(&c.mask), &u, &params(&c), n, h).is_none(),
        "0.5 entries: dense"
    );
    let t = capture(Some(&b.mask), &u, &params(&b), n, h).expect("two-valued");
    assert_eq!(
        t.summary(),
        (1.0 / 0.9, (0..n * h).filter(|i| i % 9 == 4).count())
    );
    assert!(capture(None, &u, &params(&b), n, h).is_some());
    let zeros = vec![0.0; n * h];
    assert!(
        capture(Some(&zeros), &u, &params(&b), n, h).is_none(),
        "mostly dropped: dense"
    );
    // The dense path keeps x instead.
    let (_, tape) = forward(c.d, &c.f, &params(&c), Some(&c.mask));
    assert!(tape.factored.is_none());
}

#[test]
fn a_two_valued_mask_records_the_factored_tape_and_the_same_forward() {
    for keep_all in [false, true] {
        let mut c = binary_case(6);
        if keep_all {
            c.mask = vec![1.0; c.mask.len()];
        }
        let m = (!keep_all).then_some(c.mask.as_slice());
        let (got, tape) = forward(c.d, &c.f, &params(&c), m);
        assert!(tape.factored.is_some(), "factored tape recorded");
        let (dense_gx, _) = forward_dense(c.d, &c.f, &params(&c), m);
        assert_eq!(got, dense_gx, "the forward product is the dense one");
        for (a, r) in got.iter().zip(dense(&c)) {
            assert!((a - r).abs() < 1e-5 * (1.0 + r.abs()), "{a} vs {r}");
        }
    }
}

#[test]
fn factored_backward_matches_the_dense_path_and_finite_differences() {
    let c = binary_case(7);
    let (d, n) = (c.d, c.d.batch * c.d.steps);
    let m = Some(c.mask.as_slice());
    let mut rng = SeededRng::new(11);
    let dgx = rand(&mut rng, n * 3 * d.hidden);
    let (_, tape) = forward(d, &c.f, &params(&c), m);
    assert!(tape.factored.is_some());
    let g = backward(d, &c.f, &params(&c), m, &tape, &dgx);
    let (_, dense_tape) = forward_dense(d, &c.f, &params(&c), m);
    let gd = backward(d, &c.f, &params(&c), m, &dense_tape, &dgx);
    for (name, a, b) in [
        ("P", &g.p, &gd.p),
        ("b_p", &g.b_p, &gd.b_p),
        ("c", &g.c, &gd.c),
        ("W_i", &g.w_i, &gd.w_i),
        ("b_i", &g.b_i, &gd.b_i),
    ] {
        assert_eq!(a.len(), b.len(), "{name}");
        for (i, (x, y)) in a.iter().zip(b.iter()).enumerate() {
            assert!(
                (x - y).abs() < 1e-5 * (1.0 + y.abs()),
                "{name}[{i}]: {x} vs {y}"
            );
        }
    }
    // And against central differences of the factored forward.
    let loss = |cc: &Case| -> f64 {
        forward(d, &cc.f, &params(cc), m)
            .0
            .iter()
            .zip(&dgx)
            .map(|(a, b)| (*a as f64) * (*b as f64))
            .sum()
    };
    let mut cc = binary_case(7);
    for i in 0..cc.w_i.len() {
        let base = cc.w_i[i];
        cc.w_i[i] = base + 0.5;
        let up = loss(&cc);
        cc.w_i[i] = base - 0.5;
        let down = loss(&cc);
        cc.w_i[i] = base;
        let fd = (up - down) as f32;
        assert!((fd - g.w_i[i]).abs() < 1e-3 * (1.0 + fd.abs()), "W_i[{i}]");
    }
}
