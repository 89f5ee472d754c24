//! AdamW with global-norm clipping (openpi / paper App. A.6: β1 0.9, β2 0.95, ε 1e-8,
//! weight decay 1e-10, clip 1.0) and a linear-warmup-then-constant schedule.
//!
//! Written here rather than taken from `burn-optim` because the paper clips the *global* gradient
//! norm and `--resume` must be bitwise: the moments are kept per parameter path and saved as
//! plain tensors. Update (PyTorch AdamW): `p ← p (1 − lr·wd) − lr · m̂ / (√v̂ + ε)`.
//!
//! The update is fused: gradients, parameters and moments of all trainable tensors are laid end
//! to end (in path order) and updated with a dozen whole-vector ops, instead of a dozen ops per
//! parameter tensor. Element by element it is the same arithmetic as a per-tensor update.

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
    parked: BTreeMap<String, (Tensor<1>, Tensor<1>)>,
}

/// `(m, v)` of the parameters in `layout` (`(path, element count)` in path order), end to end.
#[derive(Clone, Debug)]
struct FlatMoments {
    layout: Vec<(String, usize)>,
    m: Tensor<1>,
    v: Tensor<1>,
    /// Per-element L2 gradient coefficients `2λ` (0 off the selected parameters), by `λ`.
    l2: Option<(f32, Tensor<1>)>,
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
    /// Per-path views of the flat moments.
    fn split(&self) -> Vec<(String, (Tensor<1>, Tensor<1>))> {
        let mut off = 0;
        self.layout
            .iter()
            .map(|(p, n)| {
                let r = off..off + n;
                off += n;
                (
                    p.clone(),
                    (self.m.clone().slice(r.clone()), self.v.clone().slice(r)),
                )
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
fn l2_coefficients(
    layout: &[(String, usize)],
    p: L2Penalty,
    device: &burn::tensor::Device,
) -> Tensor<1> {
    let mut c = Vec::with_capacity(layout.iter().map(|(_, n)| n).sum());
    for (path, n) in layout {
        let v = if (p.select)(path) {
            2.0 * p.weight
        } else {
            0.0
        };
        c.extend(std::iter::repeat_n(v, *n));
    }
    let n = c.len();
    Tensor::from_data(TensorData::new(c, [n]), device)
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
        device: &burn::tensor::Device,
    ) -> (Tensor<1>, Tensor<1>, Option<(f32, Tensor<1>)>) {
        if let Some(f) = self.flat.take() {
            if f.layout == layout {
                return (f.m, f.v, f.l2);
            }
            self.parked.extend(f.split());
        }
        let (mut ms, mut vs) = (Vec::new(), Vec::new());
        for (p, n) in layout {
            let (m, v) = self.parked.remove(p).unwrap_or_else(|| {
                let z = Tensor::<1>::zeros([*n], device);
                (z.clone(), z)
            });
            ms.push(m);
            vs.push(v);
        }
        (Tensor::cat(ms, 0), Tensor::cat(vs, 0), None)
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
        let (g, vals) = collect(&m, grads, true);
        self.steps += 1;
        if g.is_empty() {
            return (
                m,
                StepReport {
                    grad_norm: 0.0,
                    l2_value: 0.0,
                },
            );
        }
        let layout: Vec<(String, usize)> =
            g.iter().map(|(p, t)| (p.clone(), t.dims()[0])).collect();
        let grad = Tensor::cat(g.values().cloned().collect(), 0);
        let device = grad.device();
        let values = Tensor::cat(layout.iter().map(|(p, _)| vals[p].clone()).collect(), 0);
        let (m0, v0, l2_cached) = self.moments_for(&layout, &device);
        let mut l2_keep = None;
        let mut l2_value = 0.0;
        let grad = match l2.filter(|p| p.weight != 0.0) {
            Some(p) => {
                let coef = match l2_cached {
                    Some((w, c)) if w == p.weight => c,
                    _ => l2_coefficients(&layout, p, &device),
                };
                let wv = coef.clone().mul(values.clone());
                // λ Σ θ² = ½ Σ (2λθ) θ
                l2_value = 0.5
                    * crate::model_io::host_vec(wv.clone().mul(values.clone()).sum())
                        .first()
                        .copied()
                        .unwrap_or(f32::NAN);
                l2_keep = Some((p.weight, coef));
                grad + wv
            }
            None => grad,
        };
        let norm = norm_of(&grad);
        let s = self.settings.clone();
        let clip = if s.clip_norm > 0.0 && norm > s.clip_norm {
            s.clip_norm / (norm + 1e-6)
        } else {
            1.0
        };
        let t = self.steps as i32;
        let lr = lr as f32;
        let grad = if clip != 1.0 {
            grad.mul_scalar(clip)
        } else {
            grad
        };
        let mo = m0.mul_scalar(s.beta1) + grad.clone().mul_scalar(1.0 - s.beta1);
        let vo = v0.mul_scalar(s.beta2) + grad.square().mul_scalar(1.0 - s.beta2);
        let mhat = mo.clone().div_scalar(1.0 - s.beta1.powi(t));
        let vhat = vo.clone().div_scalar(1.0 - s.beta2.powi(t));
        let upd = mhat.div(vhat.sqrt().add_scalar(s.eps)).mul_scalar(lr);
        let new = values.mul_scalar(1.0 - lr * s.weight_decay) - upd;
        let mut off = 0;
        let pieces: BTreeMap<String, Tensor<1>> = layout
            .iter()
            .map(|(p, n)| {
                let piece = new.clone().slice(off..off + n);
                off += n;
                (p.clone(), piece)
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
    fn all_moments(&self) -> BTreeMap<String, (Tensor<1>, Tensor<1>)> {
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
            out.insert(format!("m/{p}"), m.to_data());
            out.insert(format!("v/{p}"), v.to_data());
        }
        out
    }

    /// Restores moments saved by [`state_tensors`](Self::state_tensors).
    pub fn load_state_tensors(
        &mut self,
        tensors: BTreeMap<String, TensorData>,
        device: &burn::tensor::Device,
    ) {
        let mut ms = BTreeMap::new();
        let mut vs = BTreeMap::new();
        for (k, d) in tensors {
            if let Some(p) = k.strip_prefix("m/") {
                ms.insert(p.to_string(), Tensor::<1>::from_data(d, device));
            } else if let Some(p) = k.strip_prefix("v/") {
                vs.insert(p.to_string(), Tensor::<1>::from_data(d, device));
            }
        }
        self.flat = None;
        self.parked = ms
            .into_iter()
            .filter_map(|(p, m)| vs.remove(&p).map(|v| (p, (m, v))))
            .collect();
    }
}
