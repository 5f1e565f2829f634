//! torchvision weight import from `.pth` (PyTorch pickle, read by burn-store's pure-Rust reader)
//! and `.safetensors` files.
//!
//! Our modules keep torchvision's parameter names, so the only renames are
//! `downsample.0/1 → downsample.conv/bn`, dropping `num_batches_tracked` and an optional
//! `state_dict.`/`module.` prefix (training checkpoints, DataParallel). BatchNorm
//! `weight/bias → gamma/beta` and the Linear transpose are burn-store's [`PyTorchToBurnAdapter`].
//! Importing RGB weights into a stem of another channel count (the depth branch: 1 channel for
//! metric depth, 3 for HHA or normals, which take the RGB filters as they are) gives every input
//! channel the mean of the three colour filters (the usual rule for depth stems; it keeps the
//! filters' spatial pattern, which is what transfers). Any other disagreement fails with a list of every missing, unexpected and
//! mis-shaped key; `fc.*` in the file is ignored (and reported) when the backbone has no `fc`,
//! which is how ImageNet classifiers are loaded as backbones.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

use burn::store::burn_pack::Tensor as PackTensor;
use burn::store::{
    BurnToPyTorchAdapter, ModuleSnapshot, ModuleStore, PyTorchToBurnAdapter, PytorchStore, SafetensorsStore,
};
use burn::tensor::{DType, TensorData};

use super::net::ResNet;
use crate::error::{ModelError, Result};

/// What an import did.
#[derive(Debug, Clone, PartialEq)]
pub struct ImportReport {
    /// Parameters and buffers written into the model.
    pub applied: usize,
    /// Keys of the file that were deliberately left out (`fc.*` for a backbone without `fc`).
    pub ignored: Vec<String>,
    /// Whether the stem filters were averaged over the colour channels.
    pub stem_averaged: bool,
}

/// Maps a torchvision state-dict key onto our parameter path; `None` for keys that carry no
/// model state.
pub fn torchvision_key(key: &str) -> Option<String> {
    let key = key.strip_prefix("state_dict.").unwrap_or(key);
    let key = key.strip_prefix("module.").unwrap_or(key);
    if key.ends_with("num_batches_tracked") {
        return None;
    }
    Some(key.replace(".downsample.0.", ".downsample.conv.").replace(".downsample.1.", ".downsample.bn."))
}

/// Reads every tensor of a `.pth`/`.pt` or `.safetensors` file, keyed by its name in the file.
fn read_tensors(path: &Path) -> Result<BTreeMap<String, PackTensor>> {
    let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
    if !path.is_file() {
        return Err(ModelError::io(path, std::io::Error::new(std::io::ErrorKind::NotFound, "no such file")));
    }
    match ext.as_str() {
        "pth" | "pt" => {
            let mut store = PytorchStore::from_file(path).map_indices_contiguous(false);
            store.get_all_tensors().cloned().map_err(|e| ModelError::parse(path, e.to_string()))
        }
        "safetensors" => {
            let mut store = SafetensorsStore::from_file(path).map_indices_contiguous(false);
            store.get_all_tensors().cloned().map_err(|e| ModelError::parse(path, e.to_string()))
        }
        _ => Err(ModelError::parse(path, "unknown weight format: expected a .pth, .pt or .safetensors file")),
    }
}

/// The stem weight `[C, 3, k, k]` averaged over its input channels and copied to each of
/// `channels` inputs: `[C, channels, k, k]`.
fn average_stem(tensor: PackTensor, channels: usize, path: &Path) -> Result<PackTensor> {
    let (name, dtype, shape, param_id, bytes) =
        tensor.into_parts().map_err(|e| ModelError::parse(path, e.to_string()))?;
    let dims = shape.to_vec();
    let [cout, cin, kh, kw] = dims[..] else {
        return Err(ModelError::parse(path, format!("{name}: expected a 4-d stem weight, found {dims:?}")));
    };
    let values: Vec<f32> = TensorData::from_bytes(bytes, shape, dtype)
        .convert::<f32>()
        .try_into_vec::<f32>()
        .map_err(|e| ModelError::parse(path, format!("{name}: {e:?}")))?;
    let k = kh * kw;
    let mut mean = vec![0f32; cout * k];
    for o in 0..cout {
        for c in 0..cin {
            for j in 0..k {
                mean[o * k + j] += values[(o * cin + c) * k + j] / cin as f32;
            }
        }
    }
    let mut out = Vec::with_capacity(cout * channels * k);
    for o in 0..cout {
        for _ in 0..channels {
            out.extend_from_slice(&mean[o * k..(o + 1) * k]);
        }
    }
    let data = TensorData::new(out, [cout, channels, kh, kw]);
    Ok(PackTensor::new(name, DType::F32, [cout, channels, kh, kw], param_id, data.into_bytes()))
}

impl ResNet {
    /// Loads torchvision ResNet weights (see the module docs for the rules).
    pub fn load_torchvision(&mut self, path: &Path) -> Result<ImportReport> {
        let file = read_tensors(path)?;
        // The model's own tensors under their PyTorch names and shapes.
        let expected: BTreeMap<String, Vec<usize>> = self
            .collect(None, Some(Box::new(BurnToPyTorchAdapter)), true)
            .into_iter()
            .map(|t| (t.name.clone(), t.shape.to_vec()))
            .collect();

        let mut provided: BTreeMap<String, PackTensor> = BTreeMap::new();
        let mut ignored = Vec::new();
        let mut unexpected = Vec::new();
        for (key, mut tensor) in file {
            let Some(name) = torchvision_key(&key) else { continue };
            if !expected.contains_key(&name) {
                if self.fc.is_none() && name.starts_with("fc.") {
                    ignored.push(key);
                } else {
                    unexpected.push(format!("  unexpected: {key} {:?}", tensor.shape.to_vec()));
                }
                continue;
            }
            tensor.name = name.clone();
            provided.insert(name, tensor);
        }

        let mut missing = Vec::new();
        let mut misshaped = Vec::new();
        let mut stem_averaged = false;
        for (name, shape) in &expected {
            let Some(tensor) = provided.remove(name) else {
                missing.push(format!("  missing: {name} {shape:?}"));
                continue;
            };
            let found = tensor.shape.to_vec();
            let tensor = if name == "conv1.weight"
                && found.len() == 4
                && shape.len() == 4
                && shape[1] != 3
                && found[1] == 3
                && (found[0], found[2], found[3]) == (shape[0], shape[2], shape[3])
            {
                stem_averaged = true;
                average_stem(tensor, shape[1], path)?
            } else if &found != shape {
                misshaped.push(format!("  mis-shaped: {name}: model {shape:?}, file {found:?}"));
                continue;
            } else {
                tensor
            };
            provided.insert(name.clone(), tensor);
        }
        if !(missing.is_empty() && unexpected.is_empty() && misshaped.is_empty()) {
            let report = [missing, unexpected, misshaped].concat().join("\n");
            return Err(ModelError::Weights { path: path.to_path_buf(), report });
        }

        let names: BTreeSet<String> = provided.keys().cloned().collect();
        let result =
            self.apply(provided.into_values().collect(), None, Some(Box::new(PyTorchToBurnAdapter)), true);
        if !result.errors.is_empty() || !result.missing.is_empty() {
            let mut lines: Vec<String> = result.errors.iter().map(|e| format!("  {e}")).collect();
            lines.extend(result.missing.iter().map(|(p, _)| format!("  missing: {p}")));
            return Err(ModelError::Weights { path: path.to_path_buf(), report: lines.join("\n") });
        }
        Ok(ImportReport { applied: names.len(), ignored, stem_averaged })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn maps_torchvision_keys() {
        assert_eq!(
            torchvision_key("layer1.0.downsample.0.weight").unwrap(),
            "layer1.0.downsample.conv.weight"
        );
        assert_eq!(
            torchvision_key("module.layer3.2.downsample.1.running_var").unwrap(),
            "layer3.2.downsample.bn.running_var"
        );
        assert_eq!(torchvision_key("bn1.weight").unwrap(), "bn1.weight");
        assert!(torchvision_key("layer2.0.bn1.num_batches_tracked").is_none());
    }
}
