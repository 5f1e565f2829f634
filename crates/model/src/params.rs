//! Parameter counting as torchvision reports it (`sum(p.numel() for p in model.parameters())`):
//! Burn's `num_params` also counts BatchNorm running statistics, which PyTorch keeps as buffers.

use burn::module::{Module, ModuleVisitor, Param};
use burn::tensor::Tensor;

/// Sums parameter sizes by their lazy shapes (no initialisation), skipping running statistics.
struct LearnableCounter {
    path: Vec<String>,
    total: usize,
}

impl ModuleVisitor for LearnableCounter {
    fn enter_module(&mut self, name: &str, _container_type: &str) {
        self.path.push(name.to_string());
    }

    fn exit_module(&mut self, _name: &str, _container_type: &str) {
        self.path.pop();
    }

    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        let leaf = self.path.last().map(String::as_str).unwrap_or("");
        if !matches!(leaf, "running_mean" | "running_var") {
            self.total += param.lazy_shape().num_elements();
        }
    }
}

/// Learnable parameters of `module`, excluding BatchNorm running mean/variance.
pub fn count_params<M: Module>(module: &M) -> usize {
    let mut counter = LearnableCounter { path: Vec::new(), total: 0 };
    module.visit(&mut counter);
    counter.total
}
