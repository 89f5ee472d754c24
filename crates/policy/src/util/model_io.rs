//! Path-addressed access to a module's float parameters (for checkpoints and the optimizer).
//!
//! Paths are Burn's module paths joined with `.`, e.g.
//! `expert_layers.0.proj.q.adapter.PhaseLora.lora_bp`. A parameter is *trainable* when its tensor
//! requires gradients.

use burn::module::{Module, ModuleMapper, ModuleVisitor, Param};
use burn::tensor::{Tensor, TensorData};
use std::collections::BTreeMap;

/// Whether a path belongs to the adapters or the router (saved in `adapter.safetensors`).
pub fn is_adapter_path(path: &str) -> bool {
    path.contains(".adapter.") || path.starts_with("router.")
}

/// A parameter's path, shape and trainability.
#[derive(Clone, Debug)]
pub struct ParamInfo {
    /// Module path.
    pub path: String,
    /// Shape.
    pub shape: Vec<usize>,
    /// Whether it requires gradients.
    pub trainable: bool,
}

struct Lister {
    stack: Vec<String>,
    out: Vec<ParamInfo>,
    data: Option<BTreeMap<String, TensorData>>,
}

impl ModuleVisitor for Lister {
    fn enter_module(&mut self, name: &str, _: &str) {
        self.stack.push(name.to_string());
    }
    fn exit_module(&mut self, _: &str, _: &str) {
        self.stack.pop();
    }
    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        let path = self.stack.join(".");
        let t = param.val();
        self.out.push(ParamInfo {
            path: path.clone(),
            shape: t.dims().to_vec(),
            trainable: param.is_require_grad(),
        });
        if let Some(d) = &mut self.data {
            d.insert(path, t.into_data());
        }
    }
}

/// Lists every float parameter.
pub fn list_params<M: Module>(m: &M) -> Vec<ParamInfo> {
    let mut l = Lister {
        stack: Vec::new(),
        out: Vec::new(),
        data: None,
    };
    m.visit(&mut l);
    l.out
}

/// Copies every float parameter to host memory, keyed by path.
pub fn param_data<M: Module>(m: &M) -> BTreeMap<String, TensorData> {
    let mut l = Lister {
        stack: Vec::new(),
        out: Vec::new(),
        data: Some(BTreeMap::new()),
    };
    m.visit(&mut l);
    l.data.expect("collected")
}

/// `(total, selected)` parameter element counts, `selected` chosen by a path predicate (e.g.
/// [`is_adapter_path`] for the trainable set of a fine-tuned model; on a device without autodiff
/// the gradient requirement cannot be queried, so counts go by path).
pub fn count_params<M: Module>(m: &M, selected: impl Fn(&str) -> bool) -> (usize, usize) {
    let all = list_params(m);
    let n = |p: &ParamInfo| p.shape.iter().product::<usize>();
    (
        all.iter().map(n).sum(),
        all.iter().filter(|p| selected(&p.path)).map(n).sum(),
    )
}

/// A mapper that calls `f(path, tensor, require_grad)` for every float parameter and keeps the
/// returned tensor, restoring the gradient requirement and the parameter id.
pub struct PathMapper<F> {
    stack: Vec<String>,
    f: F,
}

/// What a [`PathMapper`] callback returns for one parameter.
#[allow(clippy::large_enum_variant)]
pub enum MapAction<const D: usize> {
    /// Keep the parameter unchanged.
    Keep,
    /// Replace its value (same shape), with the given gradient requirement.
    Replace(Tensor<D>, bool),
}

/// A callback usable by [`PathMapper`] (generic over tensor rank).
pub trait ParamFn {
    /// Decides what to do with one parameter.
    fn call<const D: usize>(
        &mut self,
        path: &str,
        value: Tensor<D>,
        require_grad: bool,
    ) -> MapAction<D>;
}

impl<F: ParamFn> PathMapper<F> {
    /// Wraps a callback.
    pub fn new(f: F) -> Self {
        Self {
            stack: Vec::new(),
            f,
        }
    }

    /// Returns the callback (with whatever it accumulated).
    pub fn into_inner(self) -> F {
        self.f
    }
}

impl<F: ParamFn> ModuleMapper for PathMapper<F> {
    fn enter_module(&mut self, name: &str, _: &str) {
        self.stack.push(name.to_string());
    }
    fn exit_module(&mut self, _: &str, _: &str) {
        self.stack.pop();
    }
    fn map_float<const D: usize>(&mut self, param: Param<Tensor<D>>) -> Param<Tensor<D>> {
        let path = self.stack.join(".");
        let rg = param.is_require_grad();
        let value = param.val();
        let was_autodiff = value.is_autodiff();
        match self.f.call(&path, value, rg) {
            MapAction::Keep => param,
            MapAction::Replace(t, rg) => {
                let (id, _old, mapper) = param.consume();
                let t = if was_autodiff {
                    t.inner().autodiff()
                } else {
                    t.inner()
                };
                Param::from_mapped_value(id, t, mapper).set_require_grad(rg)
            }
        }
    }
}

/// Sets `require_grad` by a path predicate (used to freeze the base in fine-tuning).
pub fn set_trainable<M: Module>(m: M, trainable: impl Fn(&str) -> bool) -> M {
    struct S<P>(P);
    impl<P: Fn(&str) -> bool> ParamFn for S<P> {
        fn call<const D: usize>(&mut self, path: &str, value: Tensor<D>, rg: bool) -> MapAction<D> {
            let want = (self.0)(path);
            if want == rg {
                MapAction::Keep
            } else {
                MapAction::Replace(value.detach(), want)
            }
        }
    }
    m.map(&mut PathMapper::new(S(trainable)))
}

/// Copies a float tensor to a host `Vec<f32>`.
pub fn host_vec<const D: usize>(t: Tensor<D>) -> Vec<f32> {
    t.into_data()
        .convert::<f32>()
        .try_to_vec::<f32>()
        .unwrap_or_default()
}
