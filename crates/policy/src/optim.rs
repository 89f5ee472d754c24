//! AdamW with global-norm clipping (openpi / paper App. A.6: β1 0.9, β2 0.95, ε 1e-8,
//! weight decay 1e-10, clip 1.0) and a linear-warmup-then-constant schedule.
//!
//! Written here rather than taken from `burn-optim` because the paper clips the *global* gradient
//! norm and `--resume` must be bitwise: the moments are kept per parameter path and saved as
//! plain tensors. Update (PyTorch AdamW): `p ← p (1 − lr·wd) − lr · m̂ / (√v̂ + ε)`.
//!
//! The update is fused and runs on the host: gradients, parameters and moments of all trainable
//! tensors are laid end to end (in path order) in `f32` vectors and updated in one pass over
//! fixed-size blocks (in parallel; the block split does not depend on the thread count, so the
//! result is bitwise the same on any number of threads). Element by element it is the same
//! arithmetic as a per-tensor update. On a GPU device this costs one download of the gradients and
//! values and one upload of the new values per step.

use crate::model_io::{MapAction, ParamFn, PathMapper};
use burn::module::{Module, ModuleVisitor, Param};
use burn::tensor::{Gradients, Tensor, TensorData};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// AdamW hyper-parameters.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct AdamWSettings {
    /// β1.
    pub beta1: f32,
    /// β2.
    pub beta2: f32,
    /// ε.
    pub eps: f32,
    /// Decoupled weight decay.
    pub weight_decay: f32,
    /// Global gradient-norm clip (≤ 0 disables).
    pub clip_norm: f32,
}

impl Default for AdamWSettings {
    fn default() -> Self {
        Self {
            beta1: 0.9,
            beta2: 0.95,
            eps: 1e-8,
            weight_decay: 1e-10,
            clip_norm: 1.0,
        }
    }
}

/// Learning rate at `step` (0-based): linear warmup from `peak/(warmup+1)` to `peak`, then constant.
pub fn learning_rate(step: usize, peak: f64, warmup: usize) -> f64 {
    if step < warmup {
        peak * (step + 1) as f64 / (warmup + 1) as f64
    } else {
        peak
    }
}

/// AdamW state: step count and first/second moments of every trainable parameter.
#[derive(Clone, Debug, Default)]
pub struct AdamW {
    /// Settings.
    pub settings: AdamWSettings,
    /// Optimizer steps taken.
    pub steps: usize,
    /// Moments laid end to end over the trainable set of the last step.
    flat: Option<FlatMoments>,
    /// Moments of parameters outside that set (e.g. restored before the first step).
    parked: BTreeMap<String, Moments>,
}

/// First and second moments of one parameter, flattened.
type Moments = (Vec<f32>, Vec<f32>);

/// `(m, v)` of the parameters in `layout` (`(path, element count)` in path order), end to end.
#[derive(Clone, Debug)]
struct FlatMoments {
    layout: Vec<(String, usize)>,
    m: Vec<f32>,
    v: Vec<f32>,
    /// Per-element L2 gradient coefficients `2λ` (0 off the selected parameters), by `λ`.
    l2: Option<(f32, Vec<f32>)>,
}

/// An L2 penalty `λ Σ ||θ||²` over selected parameters, applied by the optimizer as its exact
/// gradient `2λθ`, added to the loss gradient before clipping (the same update as having the
/// penalty in the loss, without ~3 autodiff nodes per penalised tensor).
#[derive(Clone, Copy, Debug)]
pub struct L2Penalty {
    /// `λ`.
    pub weight: f32,
    /// Which parameter paths it covers.
    pub select: fn(&str) -> bool,
}

/// What one optimizer step reports.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepReport {
    /// Pre-clip global gradient norm (the L2 gradient included).
    pub grad_norm: f32,
    /// Value `λ Σ ||θ||²` of the L2 penalty before the update (0 without one).
    pub l2_value: f32,
}

impl FlatMoments {
    /// Per-path copies of the flat moments.
    fn split(&self) -> Vec<(String, Moments)> {
        let mut off = 0;
        self.layout
            .iter()
            .map(|(p, n)| {
                let r = off..off + n;
                off += n;
                (p.clone(), (self.m[r.clone()].to_vec(), self.v[r].to_vec()))
            })
            .collect()
    }
}

struct GradCollector<'a> {
    grads: &'a Gradients,
    stack: Vec<String>,
    out: BTreeMap<String, Tensor<1>>,
    /// Also collect the current values (flattened, inner backend) of those parameters.
    values: Option<BTreeMap<String, Tensor<1>>>,
}

impl ModuleVisitor for GradCollector<'_> {
    fn enter_module(&mut self, name: &str, _: &str) {
        self.stack.push(name.to_string());
    }
    fn exit_module(&mut self, _: &str, _: &str) {
        self.stack.pop();
    }
    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        if !param.is_require_grad() {
            return;
        }
        if let Some(g) = param.val().grad(self.grads) {
            let n = g.shape().num_elements();
            let path = self.stack.join(".");
            if let Some(values) = &mut self.values {
                values.insert(path.clone(), param.val().inner().reshape([n]));
            }
            self.out.insert(path, g.reshape([n]));
        }
    }
}

fn collect<M: Module>(
    m: &M,
    grads: &Gradients,
    values: bool,
) -> (BTreeMap<String, Tensor<1>>, BTreeMap<String, Tensor<1>>) {
    let mut c = GradCollector {
        grads,
        stack: Vec::new(),
        out: BTreeMap::new(),
        values: values.then(BTreeMap::new),
    };
    m.visit(&mut c);
    (c.out, c.values.unwrap_or_default())
}

/// Gradients of every trainable parameter, flattened, keyed by path.
pub fn collect_grads<M: Module>(m: &M, grads: &Gradients) -> BTreeMap<String, Tensor<1>> {
    collect(m, grads, false).0
}

/// Global L2 norm of a gradient set.
pub fn global_norm(grads: &BTreeMap<String, Tensor<1>>) -> f32 {
    if grads.is_empty() {
        return 0.0;
    }
    norm_of(&Tensor::cat(grads.values().cloned().collect(), 0))
}

fn norm_of(flat: &Tensor<1>) -> f32 {
    crate::model_io::host_vec(flat.clone().square().sum())
        .first()
        .map(|v| v.sqrt())
        .unwrap_or(f32::NAN)
}

/// Writes updated values back (same shapes, same gradient requirement).
struct WriteBack {
    values: BTreeMap<String, Tensor<1>>,
}

impl ParamFn for WriteBack {
    fn call<const D: usize>(&mut self, path: &str, value: Tensor<D>, rg: bool) -> MapAction<D> {
        match self.values.remove(path) {
            Some(v) => MapAction::Replace(v.reshape(value.dims()), rg),
            None => MapAction::Keep,
        }
    }
}

/// `2λ` on the elements of selected parameters, 0 elsewhere, over `layout`.
fn l2_coefficients(layout: &[(String, usize)], p: L2Penalty) -> Vec<f32> {
    let mut c = Vec::with_capacity(layout.iter().map(|(_, n)| n).sum());
    for (path, n) in layout {
        let v = if (p.select)(path) {
            2.0 * p.weight
        } else {
            0.0
        };
        c.extend(std::iter::repeat_n(v, *n));
    }
    c
}

/// Elements per block of the fused update (fixed, so sums do not depend on the thread count).
const BLOCK: usize = 1 << 14;

/// Appends the elements of a flattened tensor to `out`.
fn extend_host(out: &mut Vec<f32>, t: &Tensor<1>) {
    let d = t.clone().into_data().convert::<f32>();
    match d.as_slice::<f32>() {
        Ok(s) => out.extend_from_slice(s),
        Err(_) => out.extend(d.iter::<f32>()),
    }
}

impl AdamW {
    /// A fresh optimizer.
    pub fn new(settings: AdamWSettings) -> Self {
        Self {
            settings,
            steps: 0,
            flat: None,
            parked: BTreeMap::new(),
        }
    }

    /// Moments of `layout`, end to end (and the cached L2 coefficients): those of the last step
    /// when the trainable set is the same, otherwise re-assembled (zeros for parameters without
    /// moments yet, which gives the first-step moments `(1 − β) g` exactly).
    #[allow(clippy::type_complexity)]
    fn moments_for(
        &mut self,
        layout: &[(String, usize)],
    ) -> (Vec<f32>, Vec<f32>, Option<(f32, Vec<f32>)>) {
        if let Some(f) = self.flat.take() {
            if f.layout == layout {
                return (f.m, f.v, f.l2);
            }
            self.parked.extend(f.split());
        }
        let total = layout.iter().map(|(_, n)| n).sum();
        let (mut ms, mut vs) = (Vec::with_capacity(total), Vec::with_capacity(total));
        for (p, n) in layout {
            match self.parked.remove(p) {
                Some((m, v)) if m.len() == *n && v.len() == *n => {
                    ms.extend_from_slice(&m);
                    vs.extend_from_slice(&v);
                }
                _ => {
                    ms.extend(std::iter::repeat_n(0.0, *n));
                    vs.extend(std::iter::repeat_n(0.0, *n));
                }
            }
        }
        (ms, vs, None)
    }

    /// One update of every trainable parameter of `m` that has a gradient. Returns the updated
    /// module and the pre-clip global gradient norm.
    pub fn step<M: Module>(&mut self, m: M, grads: &Gradients, lr: f64) -> (M, f32) {
        let (m, r) = self.step_with_l2(m, grads, lr, None);
        (m, r.grad_norm)
    }

    /// [`step`](Self::step) with an optional L2 penalty applied as its gradient.
    pub fn step_with_l2<M: Module>(
        &mut self,
        m: M,
        grads: &Gradients,
        lr: f64,
        l2: Option<L2Penalty>,
    ) -> (M, StepReport) {
        use rayon::prelude::*;
        let (g, vals) = collect(&m, grads, true);
        self.steps += 1;
        let Some(device) = g.values().next().map(|t| t.device()) else {
            return (
                m,
                StepReport {
                    grad_norm: 0.0,
                    l2_value: 0.0,
                },
            );
        };
        let layout: Vec<(String, usize)> =
            g.iter().map(|(p, t)| (p.clone(), t.dims()[0])).collect();
        let total: usize = layout.iter().map(|(_, n)| n).sum();
        let (mut grad, mut values) = (Vec::with_capacity(total), Vec::with_capacity(total));
        for (p, _) in &layout {
            extend_host(&mut grad, &g[p]);
            extend_host(&mut values, &vals[p]);
        }
        let (mut mo, mut vo, l2_cached) = self.moments_for(&layout);
        // One pass: the L2 gradient 2λθ is added (its value λ Σ θ² = ½ Σ (2λθ) θ summed), and
        // the squared norm of the total gradient accumulated, per block in f64.
        let penalty = l2.filter(|p| p.weight != 0.0);
        let coef = penalty.map(|p| match l2_cached {
            Some((w, c)) if w == p.weight => c,
            _ => l2_coefficients(&layout, p),
        });
        let parts: Vec<(f64, f64)> = match &coef {
            Some(coef) => grad
                .par_chunks_mut(BLOCK)
                .zip(values.par_chunks(BLOCK))
                .zip(coef.par_chunks(BLOCK))
                .map(|((g, v), c)| {
                    let (mut l2v, mut sq) = (0.0f64, 0.0f64);
                    for ((g, &v), &c) in g.iter_mut().zip(v).zip(c) {
                        let wv = c * v;
                        l2v += (wv * v) as f64;
                        *g += wv;
                        sq += (*g as f64) * (*g as f64);
                    }
                    (l2v, sq)
                })
                .collect(),
            None => grad
                .par_chunks(BLOCK)
                .map(|g| (0.0, g.iter().map(|&v| (v as f64) * (v as f64)).sum()))
                .collect(),
        };
        let l2_value = (0.5 * parts.iter().map(|p| p.0).sum::<f64>()) as f32;
        let norm = parts.iter().map(|p| p.1).sum::<f64>().sqrt() as f32;
        let l2_keep = penalty.zip(coef).map(|(p, c)| (p.weight, c));
        let s = self.settings.clone();
        let clip = if s.clip_norm > 0.0 && norm > s.clip_norm {
            s.clip_norm / (norm + 1e-6)
        } else {
            1.0
        };
        let t = self.steps as i32;
        let lr = lr as f32;
        let (b1, b2) = (s.beta1, s.beta2);
        let (c1, c2) = (1.0 - b1.powi(t), 1.0 - b2.powi(t));
        let decay = 1.0 - lr * s.weight_decay;
        values
            .par_chunks_mut(BLOCK)
            .zip(grad.par_chunks(BLOCK))
            .zip(mo.par_chunks_mut(BLOCK))
            .zip(vo.par_chunks_mut(BLOCK))
            .for_each(|(((x, g), m), v)| {
                for (((x, &g), m), v) in x.iter_mut().zip(g).zip(m).zip(v) {
                    let g = if clip != 1.0 { g * clip } else { g };
                    *m = *m * b1 + g * (1.0 - b1);
                    *v = *v * b2 + (g * g) * (1.0 - b2);
                    let upd = (*m / c1) / ((*v / c2).sqrt() + s.eps) * lr;
                    *x = *x * decay - upd;
                }
            });
        let mut off = 0;
        let pieces: BTreeMap<String, Tensor<1>> = layout
            .iter()
            .map(|(p, n)| {
                let piece = values[off..off + n].to_vec();
                off += n;
                (
                    p.clone(),
                    Tensor::from_data(TensorData::new(piece, [*n]), &device),
                )
            })
            .collect();
        self.flat = Some(FlatMoments {
            layout,
            m: mo,
            v: vo,
            l2: l2_keep,
        });
        let m = m.map(&mut PathMapper::new(WriteBack { values: pieces }));
        (
            m,
            StepReport {
                grad_norm: norm,
                l2_value,
            },
        )
    }

    /// Every parameter's moments by path.
    fn all_moments(&self) -> BTreeMap<String, Moments> {
        let mut all = self.parked.clone();
        if let Some(f) = &self.flat {
            all.extend(f.split());
        }
        all
    }

    /// Moments as host tensors `m/<path>`, `v/<path>` (for checkpoints).
    pub fn state_tensors(&self) -> BTreeMap<String, TensorData> {
        let mut out = BTreeMap::new();
        for (p, (m, v)) in self.all_moments() {
            let n = m.len();
            out.insert(format!("m/{p}"), TensorData::new(m, [n]));
            out.insert(format!("v/{p}"), TensorData::new(v, [n]));
        }
        out
    }

    /// Restores moments saved by [`state_tensors`](Self::state_tensors).
    pub fn load_state_tensors(
        &mut self,
        tensors: BTreeMap<String, TensorData>,
        _device: &burn::tensor::Device,
    ) {
        let mut ms = BTreeMap::new();
        let mut vs = BTreeMap::new();
        for (k, d) in tensors {
            let Ok(v) = d.convert::<f32>().try_into_vec::<f32>() else {
                continue;
            };
            if let Some(p) = k.strip_prefix("m/") {
                ms.insert(p.to_string(), v);
            } else if let Some(p) = k.strip_prefix("v/") {
                vs.insert(p.to_string(), v);
            }
        }
        self.flat = None;
        self.parked = ms
            .into_iter()
            .filter_map(|(p, m)| vs.remove(&p).map(|v| (p, (m, v))))
            .collect();
    }
}
