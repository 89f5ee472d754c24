//! Host copies of flex backend tensors, for the fused ops ([`crate::kernels::router_op`],
//! [`crate::kernels::phaselora_op`]).

use burn::backend::Flex;
use burn::backend::tensor::FloatTensor;
use burn::tensor::TensorData;

/// The elements of an `f32` flex tensor, row-major.
pub(crate) fn host(t: &FloatTensor<Flex>) -> Vec<f32> {
    match t.as_slice::<f32>() {
        Some(s) => s.to_vec(),
        None => t
            .to_contiguous()
            .as_slice::<f32>()
            .map(<[f32]>::to_vec)
            .unwrap_or_else(|| {
                t.clone()
                    .into_data()
                    .try_into_vec::<f32>()
                    .expect("fused op: f32 tensor")
            }),
    }
}

/// A flex tensor of `shape` from row-major host data.
pub(crate) fn from_host(v: Vec<f32>, shape: Vec<usize>) -> FloatTensor<Flex> {
    FloatTensor::<Flex>::from_data(TensorData::new(v, shape))
}

/// A read-only host view of a float tensor's elements, row-major: borrowed from the tensor's
/// storage when it is a contiguous `f32` flex tensor (no copy), else one host copy (other
/// devices, other layouts).
pub(crate) enum HostView {
    /// The flex tensor itself (its storage is shared, not copied).
    Flex(FloatTensor<Flex>),
    /// A host copy.
    Owned(Vec<f32>),
}

impl HostView {
    /// A view of `t` (a clone of the handle; the data is not copied on the flex backend).
    pub(crate) fn of<const D: usize>(t: &burn::tensor::Tensor<D>) -> Self {
        if let Ok(ft) = t.clone().try_into_primitive::<Flex>()
            && ft.as_slice::<f32>().is_some()
        {
            return Self::Flex(ft);
        }
        Self::Owned(crate::util::model_io::host_vec(t.clone()))
    }

    /// The elements.
    pub(crate) fn as_slice(&self) -> &[f32] {
        match self {
            Self::Flex(t) => t
                .as_slice::<f32>()
                .expect("HostView::of keeps only flex tensors with an f32 view"),
            Self::Owned(v) => v,
        }
    }
}
