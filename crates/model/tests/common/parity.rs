//! Shared by the parity test and the `parity_check` example: the counter-based weight generator
//! of `scripts/parity_resnet.py` (bit-identical: integer hashing, one f64 affine map, one cast),
//! a minimal safetensors writer, and relative-error comparison against torchvision outputs.
#![allow(dead_code)]

use std::collections::BTreeMap;
use std::path::Path;

use burn::store::{BurnToPyTorchAdapter, ModuleSnapshot, ModuleStore, SafetensorsStore};
use burn::tensor::{Device, Tensor, TensorData};
use matmap_model::resnet::ResNet;

pub fn fnv1a64(text: &str) -> u64 {
    text.bytes().fold(0xCBF2_9CE4_8422_2325, |h, b| (h ^ b as u64).wrapping_mul(0x100_0000_01B3))
}

/// splitmix64 over counters `seed + (i+1)·golden`; top 24 bits / 2^24.
pub fn uniform01(key: &str, n: usize) -> Vec<f64> {
    let seed = fnv1a64(key);
    (1..=n as u64)
        .map(|i| {
            let mut z = seed.wrapping_add(i.wrapping_mul(0x9E37_79B9_7F4A_7C15));
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^= z >> 31;
            (z >> 40) as f64 / (1u64 << 24) as f64
        })
        .collect()
}

fn value_range(key: &str, shape: &[usize]) -> (f64, f64) {
    let leaf = key.rsplit('.').next().unwrap_or("");
    let is_bn = format!(".{key}").contains(".bn") || key.contains(".downsample.1.");
    if is_bn {
        return match leaf {
            "weight" | "running_var" => (0.5, 1.5),
            _ => (-0.2, 0.2),
        };
    }
    if key.starts_with("fc.") {
        let bound = if leaf == "weight" { (1.0 / shape[1] as f64).sqrt() } else { 0.1 };
        return (-bound, bound);
    }
    let fan_in: usize = shape[1..].iter().product();
    let bound = (6.0 / fan_in as f64).sqrt();
    (-bound, bound)
}

pub fn draw(key: &str, shape: &[usize]) -> Vec<f32> {
    let (lo, hi) = value_range(key, shape);
    uniform01(key, shape.iter().product()).into_iter().map(|u| (lo + (hi - lo) * u) as f32).collect()
}

/// Our parameter path (PyTorch naming) back to torchvision's state-dict key.
pub fn torchvision_name(ours: &str) -> String {
    ours.replace(".downsample.conv.", ".downsample.0.").replace(".downsample.bn.", ".downsample.1.")
}

/// The generator's state dict for `model`'s structure, under torchvision keys and shapes.
pub fn generated_state(model: &ResNet) -> Vec<(String, Vec<usize>, Vec<f32>)> {
    model
        .collect(None, Some(Box::new(BurnToPyTorchAdapter)), true)
        .into_iter()
        .map(|t| {
            let key = torchvision_name(&t.name);
            let shape = t.shape.to_vec();
            let values = draw(&key, &shape);
            (key, shape, values)
        })
        .collect()
}

/// Writes f32 tensors as a `.safetensors` file (8-byte header length, JSON header, data).
pub fn write_safetensors(path: &Path, tensors: &[(String, Vec<usize>, Vec<f32>)]) {
    let mut header = serde_json::Map::new();
    let mut data = Vec::new();
    for (name, shape, values) in tensors {
        let start = data.len();
        data.extend(values.iter().flat_map(|v| v.to_le_bytes()));
        header.insert(
            name.clone(),
            serde_json::json!({"dtype": "F32", "shape": shape, "data_offsets": [start, data.len()]}),
        );
    }
    let mut json = serde_json::to_vec(&header).unwrap();
    while !json.len().is_multiple_of(8) {
        json.push(b' ');
    }
    let mut bytes = (json.len() as u64).to_le_bytes().to_vec();
    bytes.extend(json);
    bytes.extend(data);
    std::fs::write(path, bytes).unwrap();
}

/// Every tensor of a safetensors file as `(shape, f32 values)`.
pub fn read_safetensors(path: &Path) -> BTreeMap<String, (Vec<usize>, Vec<f32>)> {
    let mut store = SafetensorsStore::from_file(path);
    let tensors = store.get_all_tensors().unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    tensors
        .iter()
        .map(|(k, t)| {
            let (_, dtype, shape, _, bytes) = t.clone().into_parts().unwrap();
            let values = TensorData::from_bytes(bytes, shape.clone(), dtype)
                .convert::<f32>()
                .try_into_vec::<f32>()
                .unwrap();
            (k.clone(), (shape.to_vec(), values))
        })
        .collect()
}

/// The generator's input image `[1, 3, size, size]` in [-1, 1).
pub fn generated_input(size: usize, device: &Device) -> Tensor<4> {
    let values: Vec<f32> =
        uniform01("input", 3 * size * size).into_iter().map(|u| (2.0 * u - 1.0) as f32).collect();
    Tensor::from_data(TensorData::new(values, [1, 3, size, size]), device)
}

/// max |a − b| / max |b|.
pub fn relative_error(actual: &[f32], expected: &[f32]) -> f64 {
    assert_eq!(actual.len(), expected.len());
    let scale = expected.iter().fold(0f64, |m, v| m.max(v.abs() as f64)).max(f64::MIN_POSITIVE);
    let diff = actual.iter().zip(expected).fold(0f64, |m, (a, b)| m.max((a - b).abs() as f64));
    diff / scale
}

/// Runs `model` on the generator's input and compares logits and f1..f5 with `outputs`; returns
/// `(name, relative error)` per output.
pub fn compare_outputs(
    model: &ResNet,
    outputs: &BTreeMap<String, (Vec<usize>, Vec<f32>)>,
    size: usize,
    device: &Device,
) -> Vec<(String, f64)> {
    let x = generated_input(size, device);
    let features = model.features(x.clone()).levels;
    let logits = model.logits(x).expect("model built with fc");
    let mut results = Vec::new();
    let named = features
        .into_iter()
        .enumerate()
        .map(|(i, f)| (format!("f{}", i + 1), f.dims().to_vec(), f.into_data()));
    let all =
        named.chain(std::iter::once(("logits".to_string(), logits.dims().to_vec(), logits.into_data())));
    for (name, dims, data) in all {
        let (shape, expected) = outputs.get(&name).unwrap_or_else(|| panic!("reference has no `{name}`"));
        assert_eq!(&dims, shape, "{name}: shape");
        let actual = data.convert::<f32>().try_into_vec::<f32>().unwrap();
        results.push((name, relative_error(&actual, expected)));
    }
    results
}
