//! AdamW with global-norm clipping (openpi / paper App. A.6: β1 0.9, β2 0.95, ε 1e-8,
//! weight decay 1e-10, clip 1.0) and a linear-warmup-then-constant schedule.
//!
//! Written here rather than taken from `burn-optim` because the paper clips the *global* gradient
//! norm and `--resume` must be bitwise: the moments are kept per parameter path and saved as
//! plain tensors. Update (PyTorch AdamW): `p ← p (1 − lr·wd) − lr · m̂ / (√v̂ + ε)`.
//!
//! The update is fused and runs on the host (its per-parameter passes are
//! [`crate::kernels::adamw`]): gradients, parameters and moments of all trainable
//! tensors are laid end to end (in path order) in `f32` vectors and updated in one pass over
//! fixed-size blocks (in parallel; the block split does not depend on the thread count, so the
//! result is bitwise the same on any number of threads). Element by element it is the same
//! arithmetic as a per-tensor update. On a GPU device this costs one download of the gradients and
//! values and one upload of the new values per step.

use crate::kernels::adamw::{UpdateConsts, adamw_update, l2_and_norm, sq_norm};
use crate::kernels::flex_io::HostView;
use crate::kernels::simd::isa;
use crate::util::model_io::{MapAction, ParamFn, PathMapper};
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

/// Learning-rate schedule after the linear warmup.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum LrSchedule {
    /// Constant peak LR (the PhaseLoRA public code: its cosine runs from 5e-5 to 5e-5).
    #[default]
    Constant,
    /// Cosine decay from the peak to `final_ratio · peak` at the last step (openpi's
    /// `CosineDecaySchedule`: warmup 1k, peak 2.5e-5, decay to 2.5e-6, i.e. ratio 0.1).
    Cosine,
}

/// Learning rate at `step` (0-based) of `total` under `schedule`: linear warmup from
/// `peak/(warmup+1)` to `peak`, then constant or cosine down to `final_ratio · peak` at `total`.
pub fn scheduled_lr(
    schedule: LrSchedule,
    step: usize,
    total: usize,
    peak: f64,
    warmup: usize,
    final_ratio: f64,
) -> f64 {
    if step < warmup || schedule == LrSchedule::Constant {
        return learning_rate(step, peak, warmup);
    }
    let span = total.saturating_sub(warmup).max(1) as f64;
    let t = ((step - warmup) as f64 / span).min(1.0);
    let end = peak * final_ratio;
    end + (peak - end) * 0.5 * (1.0 + (std::f64::consts::PI * t).cos())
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

/// One trainable parameter during a step.
struct ParamWork {
    /// Its gradient (a view: no copy on the CPU backend).
    grad: HostView,
    /// The gradient plus the L2 term, for a penalised parameter.
    grad_l2: Option<Vec<f32>>,
    /// Its value, updated in place.
    value: Vec<f32>,
    /// L2 coefficient `2λ` (0 when not penalised).
    c: f32,
}

/// Splits `v` into consecutive mutable pieces of the given lengths.
fn split_mut<'a>(mut v: &'a mut [f32], lens: &[usize]) -> Vec<&'a mut [f32]> {
    let mut out = Vec::with_capacity(lens.len());
    for &n in lens {
        let (head, tail) = v.split_at_mut(n);
        out.push(head);
        v = tail;
    }
    out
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

    /// Moments of `layout`, end to end: those of the last step when the trainable set is the
    /// same, otherwise re-assembled (zeros for parameters without moments yet, which gives the
    /// first-step moments `(1 − β) g` exactly).
    fn moments_for(&mut self, layout: &[(String, usize)]) -> Moments {
        if let Some(f) = self.flat.take() {
            if f.layout == layout {
                return (f.m, f.v);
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
        (ms, vs)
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
        let lens: Vec<usize> = layout.iter().map(|(_, n)| *n).collect();
        // Per parameter: a view of its gradient (borrowed from the backend's storage on the CPU
        // backend), a copy of its value (updated in place below and handed back to the module)
        // and its L2 coefficient 2λ (0 when not penalised). A penalised parameter's gradient is
        // copied too, because the L2 pass adds `2λθ` to it.
        let penalty = l2.filter(|p| p.weight != 0.0);
        let mut params: Vec<ParamWork> = layout
            .par_iter()
            .map(|(p, _)| {
                let c = match penalty {
                    Some(l2) if (l2.select)(p) => 2.0 * l2.weight,
                    _ => 0.0,
                };
                ParamWork {
                    grad: HostView::of(&g[p]),
                    grad_l2: None,
                    value: HostView::of(&vals[p]).as_slice().to_vec(),
                    c,
                }
            })
            .collect();
        drop(vals);
        let isa = isa();
        // Pass 1: L2 gradient, its value (λ Σ θ² = ½ Σ (2λθ) θ) and the squared global norm,
        // per parameter in f64, summed in path order.
        let parts: Vec<(f64, f64)> = params
            .par_iter_mut()
            .map(|w| {
                if w.c == 0.0 {
                    (0.0, sq_norm(isa, w.grad.as_slice()))
                } else {
                    let mut gl = w.grad.as_slice().to_vec();
                    let r = l2_and_norm(isa, &mut gl, &w.value, w.c);
                    w.grad_l2 = Some(gl);
                    r
                }
            })
            .collect();
        let l2_value = (0.5 * parts.iter().map(|p| p.0).sum::<f64>()) as f32;
        let norm = parts.iter().map(|p| p.1).sum::<f64>().sqrt() as f32;
        let s = self.settings.clone();
        let clip = if s.clip_norm > 0.0 && norm > s.clip_norm {
            s.clip_norm / (norm + 1e-6)
        } else {
            1.0
        };
        let t = self.steps as i32;
        let lr = lr as f32;
        let k = UpdateConsts {
            clip,
            b1: s.beta1,
            b2: s.beta2,
            inv_c1: 1.0 / (1.0 - s.beta1.powi(t)),
            inv_c2: 1.0 / (1.0 - s.beta2.powi(t)),
            eps: s.eps,
            lr,
            decay: 1.0 - lr * s.weight_decay,
        };
        // Pass 2: the update, in place in the value copies.
        let (mut mo, mut vo) = self.moments_for(&layout);
        params
            .par_iter_mut()
            .zip(split_mut(&mut mo, &lens))
            .zip(split_mut(&mut vo, &lens))
            .for_each(|((w, m), v)| {
                let g = w.grad_l2.as_deref().unwrap_or_else(|| w.grad.as_slice());
                adamw_update(isa, &mut w.value, g, m, v, &k)
            });
        drop(g);
        let pieces: BTreeMap<String, Tensor<1>> = layout
            .iter()
            .zip(params)
            .map(|((p, n), w)| {
                let data = TensorData::new(w.value, [*n]);
                (p.clone(), Tensor::from_data(data, &device))
            })
            .collect();
        self.flat = Some(FlatMoments {
            layout,
            m: mo,
            v: vo,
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
