//! Helpers shared by the training test binaries.

use burn::tensor::{Device, Tensor, TensorData};

/// Logits of a material model on a fixed 32 px batch of two (RGB and 1-channel depth).
pub fn logits_of(model: &matmap_model::MaterialModel, device: &Device) -> Vec<f32> {
    let n = 2 * 32 * 32;
    let rgb: Vec<f32> = (0..3 * n).map(|i| ((i * 7919) % 255) as f32 / 255.0 - 0.5).collect();
    let depth: Vec<f32> = (0..n).map(|i| ((i * 104_729) % 97) as f32 / 97.0).collect();
    let rgb = Tensor::<4>::from_data(TensorData::new(rgb, [2, 3, 32, 32]), device);
    let depth = Tensor::<4>::from_data(TensorData::new(depth, [2, 1, 32, 32]), device);
    model.forward(rgb, depth).logits.into_data().try_to_vec::<f32>().unwrap()
}
