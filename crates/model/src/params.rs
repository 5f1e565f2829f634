//! Parameter counting as torchvision reports it (`sum(p.numel() for p in model.parameters())`):
//! Burn's `num_params` also counts BatchNorm running statistics, which PyTorch keeps as buffers.

use burn::store::ModuleSnapshot;

/// Learnable parameters of `module`, excluding BatchNorm running mean/variance.
pub fn count_params<M: ModuleSnapshot>(module: &M) -> usize {
    module
        .collect(None, None, true)
        .iter()
        .filter(|t| !(t.name.ends_with("running_mean") || t.name.ends_with("running_var")))
        .map(|t| t.shape.num_elements())
        .sum()
}
