//! Inference-time folding of BatchNorm into the convolution before it.
//!
//! In eval mode a BatchNorm after a convolution is an affine map per output channel,
//! `y = γ·(x − μ)/√(σ² + ε) + β`, with the running statistics μ, σ². With
//! `s = γ/√(σ² + ε)` it folds into the convolution: `w' = w·s` (per output channel) and
//! `b' = β − μ·s` (`+ b·s` if the convolution had a bias). flex has no batch-norm kernel: burn's
//! default `batch_norm` is four broadcast passes over the activation (sub, div, mul, add) plus
//! the per-call `sqrt`, while the folded bias is one pass inside the convolution.
//!
//! A folded model is for inference only: it no longer has BatchNorm parameters to train or
//! running statistics to update, and its parameter set differs from the checkpoint layout
//! (conv biases, no `bn*` keys), so it is never saved (`checkpoint::save` refuses it).

use burn::module::Param;
use burn::nn::BatchNorm;
use burn::nn::conv::Conv2d;
use burn::tensor::Tensor;

/// `bn(conv(x))`, or `conv(x)` once `bn` has been folded into `conv`.
pub(crate) fn conv_bn(conv: &Conv2d, bn: &Option<BatchNorm>, x: Tensor<4>) -> Tensor<4> {
    let y = crate::conv2d::conv2d(conv, x);
    match bn {
        Some(bn) => bn.forward(y),
        None => y,
    }
}

/// Folds `bn` (taken, so the forward skips it) into `conv`; a no-op when already folded.
pub(crate) fn fold(conv: &mut Conv2d, bn: &mut Option<BatchNorm>) {
    let Some(bn) = bn.take() else { return };
    let gamma = bn.gamma.val().detach();
    let [cout] = gamma.dims();
    let scale = gamma / (bn.running_var.value().detach() + bn.epsilon).sqrt();
    let shift = bn.beta.val().detach() - bn.running_mean.value().detach() * scale.clone();
    let bias = match conv.bias.take() {
        Some(b) => shift + b.val().detach() * scale.clone(),
        None => shift,
    };
    let weight = conv.weight.val().detach() * scale.reshape([cout, 1, 1, 1]);
    conv.weight = Param::from_tensor(weight);
    conv.bias = Some(Param::from_tensor(bias));
}
