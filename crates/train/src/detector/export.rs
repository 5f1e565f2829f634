//! `matmap export` of a detector checkpoint: the YOLO network (paper §III-A, OBJ) as an ONNX
//! model with burn-onnx's exporter, and `--check` against ONNX Runtime.
//!
//! The graph has one input `[batch, 3, S, S]` (batch axis dynamic, as the classifier's) and the three raw
//! head maps as outputs, strides 8, 16, 32, each `[N, 3, 5 + C, S/s, S/s]`: the anchor-major
//! layout of [`Yolo::forward_anchor_major`], i.e. [`Yolo::forward`]'s `[N, 3, S/s, S/s, 5 + C]`
//! before its last permute, because burn-onnx 0.22's exporter has no lowering for Burn's
//! `Permute` (ONNX `Transpose`); a consumer applies `transpose(0, 1, 3, 4, 2)` itself. Values are
//! logits: box decoding and NMS stay outside the graph. The check feeds the classifier's RGB check pattern
//! ([`crate::export::check_inputs`]), compares every value of the three maps with Burn's forward,
//! and fails above [`CHECK_TOLERANCE`](crate::export::CHECK_TOLERANCE); `reference_logits` holds Burn's three maps flattened and
//! concatenated in output order (anchor-major layout) so that `scripts/check-onnx.py` can repeat the check.

use std::path::Path;

use burn::tensor::{Device, Tensor, TensorData};
use burn_onnx::export::OnnxExporter;
use matmap_model::yolo::checkpoint::{ARCHITECTURE, load};
use matmap_model::yolo::{DetectorMeta, Yolo};

use crate::error::{Result, TrainError};
use crate::export::{CheckReport, ExportReport, inspect_onnx, ort_env};

/// The check images: `x[i] = (i·7919 mod 1000)/500 − 1` over the row-major flat index, the
/// classifier's RGB pattern, so one Python oracle serves both kinds.
pub fn detector_check_input(meta: &DetectorMeta, batch: usize, device: &Device) -> Tensor<4> {
    let s = meta.config.input_size;
    let x: Vec<f32> = (0..batch * 3 * s * s).map(|i| ((i * 7919) % 1000) as f32 / 500.0 - 1.0).collect();
    Tensor::from_data(TensorData::new(x, [batch, 3, s, s]), device)
}

fn load_detector(dir: &Path, device: &Device) -> Result<(Yolo, DetectorMeta)> {
    load(dir, device).map_err(|e| TrainError::invalid(dir, e.to_string()))
}

/// [`Yolo::forward`]'s maps in the exported layout: the reference is Burn's ordinary forward,
/// so the check also covers [`Yolo::forward_anchor_major`] against it.
fn anchor_major(maps: Vec<Tensor<5>>) -> Vec<Tensor<5>> {
    maps.into_iter().map(|m| m.permute([0, 1, 4, 2, 3])).collect()
}

/// Burn's three head maps, flattened and concatenated in output order.
fn flat_outputs(maps: Vec<Tensor<5>>) -> Result<Vec<f32>> {
    let mut out = Vec::new();
    for m in maps {
        let v = m
            .into_data()
            .convert::<f32>()
            .try_to_vec::<f32>()
            .map_err(|e| TrainError::Config(format!("{e:?}")))?;
        out.extend(v);
    }
    Ok(out)
}

/// The detector's graph input and its outputs, the raw head maps at strides 8, 16 and 32
/// (YOLO's levels P3, P4, P5).
pub const IMAGES_INPUT: &str = "images";
pub const PREDICTION_OUTPUTS: [&str; 3] = ["predictions_p3", "predictions_p4", "predictions_p5"];

/// Exports the detector checkpoint in `checkpoint_dir` to `onnx` (written atomically) with a
/// traced batch `batch` (the graph's batch axis is dynamic).
pub fn export_detector(
    checkpoint_dir: &Path,
    onnx: &Path,
    batch: usize,
    device: &Device,
) -> Result<ExportReport> {
    if batch == 0 {
        return Err(TrainError::Config("--batch must be at least 1".into()));
    }
    // The exporter moves the module's state to its capture device: export a copy of its own.
    let (model, meta) = load_detector(checkpoint_dir, device)?;
    let (reference, _) = load_detector(checkpoint_dir, device)?;
    let images = detector_check_input(&meta, batch, device);
    let reference_logits = flat_outputs(anchor_major(reference.forward(images.clone())))?;
    let exported = OnnxExporter::new()
        .export(&model, images, |m: &Yolo, x: Tensor<4>| m.forward_anchor_major(x))
        .map_err(|e| TrainError::invalid(checkpoint_dir, format!("ONNX export failed: {e}")))?;
    let named = crate::onnx_names::rename_io(exported.as_bytes(), &[IMAGES_INPUT], &PREDICTION_OUTPUTS)
        .map_err(|m| TrainError::invalid(onnx, m))?;
    let bytes = &crate::onnx_batch::dynamic_batch(&named, batch).map_err(|m| TrainError::invalid(onnx, m))?;
    let graph = inspect_onnx(bytes).map_err(|m| TrainError::invalid(onnx, m))?;
    if let Some(parent) = onnx.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent).map_err(|e| TrainError::io(parent, e))?;
    }
    matmap_data::fsutil::write_atomic(onnx, bytes)?;
    Ok(ExportReport {
        onnx: onnx.to_path_buf(),
        architecture: ARCHITECTURE.to_string(),
        batch,
        bytes: bytes.len(),
        graph,
        reference_logits,
    })
}

/// Runs the exported detector with the ONNX Runtime library `lib` and compares all three head
/// maps with Burn's forward of the same checkpoint; fails above [`CHECK_TOLERANCE`](crate::export::CHECK_TOLERANCE).
pub fn check_detector_with_onnxruntime_library(
    lib: &Path,
    checkpoint_dir: &Path,
    onnx: &Path,
    batch: usize,
    device: &Device,
) -> Result<CheckReport> {
    let env = ort_env(lib)?;
    let (model, meta) = load_detector(checkpoint_dir, device)?;
    let images = detector_check_input(&meta, batch, device);
    let [n, c, h, w] = images.dims();
    let flat = images
        .clone()
        .into_data()
        .convert::<f32>()
        .try_to_vec::<f32>()
        .map_err(|e| TrainError::Config(format!("{e:?}")))?;
    let input =
        ndarray::Array4::from_shape_vec((n, c, h, w), flat).map_err(|e| TrainError::Config(e.to_string()))?;
    let expected = anchor_major(model.forward(images));

    let ort_err = |e: ort::Error| TrainError::invalid(onnx, format!("onnxruntime: {e}"));
    let mut session =
        ort::session::Session::builder(env).map_err(ort_err)?.commit_from_file(onnx).map_err(ort_err)?;
    if session.inputs().len() != 1 {
        return Err(TrainError::invalid(
            onnx,
            format!("a detector graph has 1 input, found {}", session.inputs().len()),
        ));
    }
    let value = ort::value::TensorRef::from_array_view(&input).map_err(ort_err)?;
    let outputs = session.run(ort::inputs![IMAGES_INPUT => value]).map_err(ort_err)?;
    if outputs.len() != expected.len() {
        return Err(TrainError::invalid(
            onnx,
            format!("onnxruntime gave {} outputs, the detector has {} scales", outputs.len(), expected.len()),
        ));
    }
    let mut max_abs_diff = 0.0f32;
    for (i, map) in expected.into_iter().enumerate() {
        let want_shape: Vec<i64> = map.dims().iter().map(|&d| d as i64).collect();
        let want = flat_outputs(vec![map])?;
        let (shape, got) = outputs[PREDICTION_OUTPUTS[i]].try_extract_tensor::<f32>().map_err(ort_err)?;
        if shape.iter().copied().collect::<Vec<i64>>() != want_shape {
            return Err(TrainError::invalid(
                onnx,
                format!("output {i}: onnxruntime shape {:?}, Burn {want_shape:?}", &shape[..]),
            ));
        }
        let diff = got.iter().zip(&want).map(|(a, b)| (a - b).abs()).fold(0.0f32, f32::max);
        max_abs_diff = if diff.is_nan() { f32::NAN } else { max_abs_diff.max(diff) };
    }
    crate::export::check_report(onnx, lib, batch, max_abs_diff)
}
