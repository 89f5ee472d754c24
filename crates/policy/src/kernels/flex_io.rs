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
