//! AdamW with global-norm clipping (openpi / paper App. A.6: β1 0.9, β2 0.95, ε 1e-8,
//! weight decay 1e-10, clip 1.0) and a linear-warmup-then-constant schedule.
//!
//! Written here rather than taken from `burn-optim` because the paper clips the *global* gradient
//! norm and `--resume` must be bitwise: the moments are kept per parameter path and saved as
//! plain tensors. Update (PyTorch AdamW): `p ← p (1 − lr·wd) − lr · m̂ / (√v̂ + ε)`.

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

/// AdamW state: step count and first/second moments per parameter path (flattened).
#[derive(Clone, Debug, Default)]
pub struct AdamW {
    /// Settings.
    pub settings: AdamWSettings,
    /// Optimizer steps taken.
    pub steps: usize,
    /// `(m, v)` per path.
    pub moments: BTreeMap<String, (Tensor<1>, Tensor<1>)>,
}

struct GradCollector<'a> {
    grads: &'a Gradients,
    stack: Vec<String>,
    out: BTreeMap<String, Tensor<1>>,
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
            self.out.insert(self.stack.join("."), g.reshape([n]));
        }
    }
}

/// Gradients of every trainable parameter, flattened, keyed by path.
pub fn collect_grads<M: Module>(m: &M, grads: &Gradients) -> BTreeMap<String, Tensor<1>> {
    let mut c = GradCollector {
        grads,
        stack: Vec::new(),
        out: BTreeMap::new(),
    };
    m.visit(&mut c);
    c.out
}

/// Global L2 norm of a gradient set.
pub fn global_norm(grads: &BTreeMap<String, Tensor<1>>) -> f32 {
    let sq = grads
        .values()
        .map(|g| g.clone().square().sum())
        .reduce(|a, b| a + b);
    match sq {
        Some(s) => crate::model_io::host_vec(s)
            .first()
            .map(|v| v.sqrt())
            .unwrap_or(f32::NAN),
        None => 0.0,
    }
}

struct Update<'a> {
    opt: &'a mut AdamW,
    grads: BTreeMap<String, Tensor<1>>,
    lr: f32,
    clip: f32,
}

impl ParamFn for Update<'_> {
    fn call<const D: usize>(&mut self, path: &str, value: Tensor<D>, rg: bool) -> MapAction<D> {
        let Some(g) = self.grads.remove(path) else {
            return MapAction::Keep;
        };
        let s = self.opt.settings.clone();
        let t = self.opt.steps as i32;
        let dims = value.dims();
        let n = g.dims()[0];
        let p = value.inner().reshape([n]);
        let g = if self.clip != 1.0 {
            g.mul_scalar(self.clip)
        } else {
            g
        };
        let (m, v) = match self.opt.moments.remove(path) {
            Some((m, v)) => (
                m.mul_scalar(s.beta1) + g.clone().mul_scalar(1.0 - s.beta1),
                v.mul_scalar(s.beta2) + g.square().mul_scalar(1.0 - s.beta2),
            ),
            None => (
                g.clone().mul_scalar(1.0 - s.beta1),
                g.square().mul_scalar(1.0 - s.beta2),
            ),
        };
        let mhat = m.clone().div_scalar(1.0 - s.beta1.powi(t));
        let vhat = v.clone().div_scalar(1.0 - s.beta2.powi(t));
        let upd = mhat.div(vhat.sqrt().add_scalar(s.eps)).mul_scalar(self.lr);
        let p = p.mul_scalar(1.0 - self.lr * s.weight_decay) - upd;
        self.opt.moments.insert(path.to_string(), (m, v));
        MapAction::Replace(p.reshape(dims), rg)
    }
}

impl AdamW {
    /// A fresh optimizer.
    pub fn new(settings: AdamWSettings) -> Self {
        Self {
            settings,
            steps: 0,
            moments: BTreeMap::new(),
        }
    }

    /// One update of every trainable parameter of `m` that has a gradient. Returns the updated
    /// module and the pre-clip global gradient norm.
    pub fn step<M: Module>(&mut self, m: M, grads: &Gradients, lr: f64) -> (M, f32) {
        let g = collect_grads(&m, grads);
        let norm = global_norm(&g);
        let clip = if self.settings.clip_norm > 0.0 && norm > self.settings.clip_norm {
            self.settings.clip_norm / (norm + 1e-6)
        } else {
            1.0
        };
        self.steps += 1;
        let mut mapper = PathMapper::new(Update {
            opt: self,
            grads: g,
            lr: lr as f32,
            clip,
        });
        let m = m.map(&mut mapper);
        (m, norm)
    }

    /// Moments as host tensors `m/<path>`, `v/<path>` (for checkpoints).
    pub fn state_tensors(&self) -> BTreeMap<String, TensorData> {
        let mut out = BTreeMap::new();
        for (p, (m, v)) in &self.moments {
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
        self.moments = ms
            .into_iter()
            .filter_map(|(p, m)| vs.remove(&p).map(|v| (p, (m, v))))
            .collect();
    }
}
