//! The router's GRU input side on host slices: per row (sample `s`, step `k`),
//! `u = f P + b_p + c_s` (history features `f: [F]` projected to the hidden size, plus the
//! sample's conditioning `c_s`), `x = m ⊙ u` (dropout keep-mask `m`, already scaled) and
//! `gx = x W_i + b_i`, with the backward pass. Dense `gemm` products throughout: on this CPU a
//! dense `h × 3h` product beat a sparse treatment of the ~10 % dropped entries.

use crate::kernels::host_gemm::{View, matmul};

/// Shapes of the input side.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct InputDims {
    /// Samples.
    pub batch: usize,
    /// Steps per sample.
    pub steps: usize,
    /// History features `F`.
    pub features: usize,
    /// Hidden size `h` (`3h` gate columns).
    pub hidden: usize,
}

impl InputDims {
    fn rows(&self) -> usize {
        self.batch * self.steps
    }
    fn gates(&self) -> usize {
        3 * self.hidden
    }
}

/// Input-side parameters (row-major host slices).
#[derive(Clone, Copy, Debug)]
pub struct InputParams<'a> {
    /// `P: [F, h]`.
    pub p: &'a [f32],
    /// `b_p: [h]`.
    pub b_p: &'a [f32],
    /// `c: [batch, h]`.
    pub c: &'a [f32],
    /// `W_i: [h, 3h]`.
    pub w_i: &'a [f32],
    /// `b_i: [3h]`.
    pub b_i: &'a [f32],
}

/// What the backward pass needs: the GRU inputs `x = m ⊙ u` of the forward pass, `[rows, h]`
/// (dense path), or the factored path's tape ([`super::input_factored`]).
#[derive(Clone, Debug, Default)]
pub struct InputTape {
    x: Vec<f32>,
    pub(super) factored: Option<super::input_factored::Factored>,
}

static DENSE_ONLY: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// Makes [`backward`] take the dense path for every mask in this process (`false`, the default:
/// the factored path of [`super::input_factored`] for masks of the values `{0, σ}` and for no
/// mask; the switch is read by [`forward`], which records the tape). The A/B switch of the
/// benchmarks (`bench_policy`'s `<adapter>:dense_router_input`).
pub fn set_dense_only(on: bool) {
    DENSE_ONLY.store(on, std::sync::atomic::Ordering::Relaxed);
}

fn dense_only() -> bool {
    DENSE_ONLY.load(std::sync::atomic::Ordering::Relaxed)
        || std::env::var_os("PHASELORA_ROUTER_DENSE_INPUT").is_some_and(|v| v == "1")
}

/// Input-side gradients.
#[derive(Clone, Debug)]
pub struct InputGrads {
    /// `∂P: [F, h]`.
    pub p: Vec<f32>,
    /// `∂b_p: [h]`.
    pub b_p: Vec<f32>,
    /// `∂c: [batch, h]`.
    pub c: Vec<f32>,
    /// `∂W_i: [h, 3h]`.
    pub w_i: Vec<f32>,
    /// `∂b_i: [3h]`.
    pub b_i: Vec<f32>,
}

/// Row-major view of `data` with `cols` columns.
pub(super) fn rm(data: &[f32], cols: usize) -> View<'_> {
    View {
        data,
        rs: cols,
        cs: 1,
    }
}

/// Transposed view of the row-major `data` with `cols` columns.
pub(super) fn tr(data: &[f32], cols: usize) -> View<'_> {
    View {
        data,
        rs: 1,
        cs: cols,
    }
}

/// `gx = (m ⊙ (f P + b_p + c_s)) W_i + b_i`, `[rows, 3h]`, for features `f: [rows, F]` and an
/// optional mask `[rows, h]`, and the tape for [`backward`].
pub fn forward(
    d: InputDims,
    f: &[f32],
    prm: &InputParams,
    mask: Option<&[f32]>,
) -> (Vec<f32>, InputTape) {
    let (n, fd, h, g) = (d.rows(), d.features, d.hidden, d.gates());
    assert_eq!(f.len(), n * fd, "router input: features shape");
    assert_eq!(prm.p.len(), fd * h, "router input: P shape");
    assert_eq!(prm.b_p.len(), h, "router input: b_p shape");
    assert_eq!(prm.c.len(), d.batch * h, "router input: c shape");
    assert_eq!(prm.w_i.len(), h * g, "router input: W_i shape");
    assert_eq!(prm.b_i.len(), g, "router input: b_i shape");
    if let Some(m) = mask {
        assert_eq!(m.len(), n * h, "router input: mask shape");
    }
    forward_impl(d, f, prm, mask, !dense_only())
}

/// The forward product (any mask): `x = m ⊙ u` and one `[rows, h] × [h, 3h]` product (factoring
/// it like the backward pass was measured no faster: this dense product runs at ~38 GMAC/s).
#[cfg(test)]
pub(crate) fn forward_dense(
    d: InputDims,
    f: &[f32],
    prm: &InputParams,
    mask: Option<&[f32]>,
) -> (Vec<f32>, InputTape) {
    forward_impl(d, f, prm, mask, false)
}

/// The forward product; with `factored`, the factored backward's tape where the mask allows.
fn forward_impl(
    d: InputDims,
    f: &[f32],
    prm: &InputParams,
    mask: Option<&[f32]>,
    factored: bool,
) -> (Vec<f32>, InputTape) {
    let (n, fd, h, g) = (d.rows(), d.features, d.hidden, d.gates());
    let mut x = Vec::with_capacity(n * h);
    for row in 0..n {
        let s = row / d.steps;
        x.extend(
            prm.c[s * h..(s + 1) * h]
                .iter()
                .zip(prm.b_p)
                .map(|(c, b)| c + b),
        );
    }
    matmul(n, h, fd, &mut x, true, rm(f, fd), rm(prm.p, h));
    // x = u here: the factored tape keeps u at the dropped entries.
    let tape = if factored {
        super::input_factored::capture(mask, &x, prm, n, h)
    } else {
        None
    };
    if let Some(m) = mask {
        x.iter_mut().zip(m).for_each(|(v, m)| *v *= m);
    }
    let mut gx = Vec::with_capacity(n * g);
    for _ in 0..n {
        gx.extend_from_slice(prm.b_i);
    }
    matmul(n, g, h, &mut gx, true, rm(&x, h), rm(prm.w_i, g));
    match tape {
        Some(t) => (
            gx,
            InputTape {
                x: Vec::new(),
                factored: Some(t),
            },
        ),
        None => (gx, InputTape { x, factored: None }),
    }
}

/// Gradients of the input side from `dgx: [rows, 3h]` (the features get none).
pub fn backward(
    d: InputDims,
    f: &[f32],
    prm: &InputParams,
    mask: Option<&[f32]>,
    tape: &InputTape,
    dgx: &[f32],
) -> InputGrads {
    let (n, fd, h, g, b) = (d.rows(), d.features, d.hidden, d.gates(), d.batch);
    assert_eq!(dgx.len(), n * g, "router input: dgx shape");
    if let Some(t) = &tape.factored {
        return super::input_factored::backward(d, f, prm, t, dgx);
    }
    assert_eq!(tape.x.len(), n * h, "router input: tape shape");
    // ∂W_i = xᵀ dgx, ∂b_i = Σ_rows dgx
    let mut dw = vec![0.0f32; h * g];
    matmul(h, g, n, &mut dw, false, tr(&tape.x, h), rm(dgx, g));
    let mut db_i = vec![0.0f32; g];
    for r in dgx.chunks_exact(g) {
        db_i.iter_mut().zip(r).for_each(|(a, v)| *a += v);
    }
    // ∂u = m ⊙ (dgx W_iᵀ)
    let mut du = vec![0.0f32; n * h];
    matmul(n, h, g, &mut du, false, rm(dgx, g), tr(prm.w_i, g));
    if let Some(m) = mask {
        du.iter_mut().zip(m).for_each(|(v, m)| *v *= m);
    }
    // ∂P = fᵀ ∂u, ∂c_s = Σ_{rows of s} ∂u, ∂b_p = Σ_s ∂c_s
    let mut dp = vec![0.0f32; fd * h];
    matmul(fd, h, n, &mut dp, false, tr(f, fd), rm(&du, h));
    let mut dc = vec![0.0f32; b * h];
    for (row, r) in du.chunks_exact(h).enumerate() {
        let s = row / d.steps;
        dc[s * h..(s + 1) * h]
            .iter_mut()
            .zip(r)
            .for_each(|(a, v)| *a += v);
    }
    let mut db_p = vec![0.0f32; h];
    for r in dc.chunks_exact(h) {
        db_p.iter_mut().zip(r).for_each(|(a, v)| *a += v);
    }
    InputGrads {
        p: dp,
        b_p: db_p,
        c: dc,
        w_i: dw,
        b_i: db_i,
    }
}
