//! `matmap export`: the material classifier of a checkpoint as an ONNX model (burn-onnx's
//! experimental exporter, opset 18, weights embedded), and `--check` against ONNX Runtime.
//!
//! The exporter traces one batch (`--batch`); [`crate::onnx_batch`] then makes the batch axis
//! dynamic (docs/training.md). Graph inputs are `rgb [batch, 3, S, S]` then
//! `depth [batch, C, S, S]` (single-modality models keep only the input they use); the output is
//! `logits [batch, classes]` (names set by [`crate::onnx_names`]).
//! The ONNX Runtime library is loaded at run time from `ORT_DYLIB_PATH` (the `onnxruntime`
//! PyPI wheel's `libonnxruntime.so.*`), so nothing is downloaded at build time.
//!
//! A detector checkpoint folder ([`matmap_model::yolo::is_detector_checkpoint`]) goes to
//! [`crate::detector::export`] instead: one image input, the three raw head maps as outputs.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use burn::tensor::{Device, Tensor, TensorData};
use burn_onnx::export::OnnxExporter;
use matmap_model::{Architecture, MaterialModel};
use serde::Serialize;

use crate::error::{Result, TrainError};
use crate::evaluate::load_checkpoint;
use crate::protowire::{Proto, WIRE_LEN, WIRE_VARINT};

/// The classifier's graph input and output names.
pub const RGB_INPUT: &str = "rgb";
pub const DEPTH_INPUT: &str = "depth";
pub const LOGITS_OUTPUT: &str = "logits";

/// Largest accepted |burn − onnxruntime| over the logits of the check batch.
pub const CHECK_TOLERANCE: f32 = 1e-4;

/// What `export` wrote.
#[derive(Debug, Clone, Serialize)]
pub struct ExportReport {
    pub onnx: PathBuf,
    pub architecture: String,
    pub batch: usize,
    pub bytes: usize,
    pub graph: OnnxGraph,
    /// Burn's logits on the check inputs ([`check_inputs`]), row-major `[batch, classes]`, so
    /// that other runtimes (scripts/check-onnx.py) can be compared without running Burn.
    pub reference_logits: Vec<f32>,
}

/// The structure of an ONNX model: opset, graph inputs and outputs with their shapes, and how
/// many nodes of each operator type.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct OnnxGraph {
    pub opset: Option<i64>,
    pub inputs: Vec<ValueInfo>,
    pub outputs: Vec<ValueInfo>,
    pub ops: BTreeMap<String, usize>,
    pub initializers: usize,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ValueInfo {
    pub name: String,
    /// Static dimensions; -1 for a symbolic one.
    pub shape: Vec<i64>,
}

/// The check inputs of the checkpoint's input size: `rgb[i] = (i·7919 mod 1000)/500 − 1`,
/// `depth[i] = (i·104729 mod 997)/997` over the row-major flat index `i`.
pub fn check_inputs(
    model_in: &matmap_model::material::InputSpec,
    batch: usize,
    device: &Device,
) -> (Tensor<4>, Tensor<4>) {
    let s = model_in.crop_size;
    let c = model_in.depth_channels;
    // Deterministic, non-trivial values: a zero input would hide most numerical differences.
    let rgb: Vec<f32> = (0..batch * 3 * s * s).map(|i| ((i * 7919) % 1000) as f32 / 500.0 - 1.0).collect();
    let depth: Vec<f32> = (0..batch * c * s * s).map(|i| ((i * 104_729) % 997) as f32 / 997.0).collect();
    (
        Tensor::from_data(TensorData::new(rgb, [batch, 3, s, s]), device),
        Tensor::from_data(TensorData::new(depth, [batch, c, s, s]), device),
    )
}

/// Exports the checkpoint in `checkpoint_dir` to `onnx` (written atomically) with batch `batch`.
pub fn export_checkpoint(
    checkpoint_dir: &Path,
    onnx: &Path,
    batch: usize,
    device: &Device,
) -> Result<ExportReport> {
    if matmap_model::yolo::is_detector_checkpoint(checkpoint_dir) {
        return crate::detector::export::export_detector(checkpoint_dir, onnx, batch, device);
    }
    if batch == 0 {
        return Err(TrainError::Config("--batch must be at least 1".into()));
    }
    // The exporter leaves the module unusable (state moved to its capture device): use a copy
    // that nothing else needs.
    let (model, meta, _) = load_checkpoint(checkpoint_dir, device)?;
    let (rgb, depth) = check_inputs(&meta.input, batch, device);
    let (reference, _, _) = load_checkpoint(checkpoint_dir, device)?;
    let reference_logits = logits_vec(reference.forward(rgb.clone(), depth.clone()).logits)?;
    let exported = OnnxExporter::new()
        .export(&model, (rgb, depth), |m: &MaterialModel, (r, d): (Tensor<4>, Tensor<4>)| {
            m.forward(r, d).logits
        })
        .map_err(|e| TrainError::invalid(checkpoint_dir, format!("ONNX export failed: {e}")))?;
    let inputs: &[&str] = match (inspect_onnx(exported.as_bytes()).map(|g| g.inputs.len()), meta.config.arch)
    {
        (Ok(2), _) => &[RGB_INPUT, DEPTH_INPUT],
        (_, Architecture::DepthOnly) => &[DEPTH_INPUT],
        _ => &[RGB_INPUT],
    };
    let named = crate::onnx_names::rename_io(exported.as_bytes(), inputs, &[LOGITS_OUTPUT])
        .map_err(|m| TrainError::invalid(onnx, m))?;
    let bytes = &crate::onnx_batch::dynamic_batch(&named, batch).map_err(|m| TrainError::invalid(onnx, m))?;
    let graph = inspect_onnx(bytes).map_err(|m| TrainError::invalid(onnx, m))?;
    if let Some(parent) = onnx.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent).map_err(|e| TrainError::io(parent, e))?;
    }
    matmap_data::fsutil::write_atomic(onnx, bytes)?;
    Ok(ExportReport {
        onnx: onnx.to_path_buf(),
        architecture: meta.architecture.clone(),
        batch,
        bytes: bytes.len(),
        graph,
        reference_logits,
    })
}

fn logits_vec(t: Tensor<2>) -> Result<Vec<f32>> {
    t.into_data().convert::<f32>().try_to_vec::<f32>().map_err(|e| TrainError::Config(format!("{e:?}")))
}

/// Reads the structure of a serialized ONNX `ModelProto`.
pub fn inspect_onnx(bytes: &[u8]) -> std::result::Result<OnnxGraph, String> {
    let mut out = OnnxGraph::default();
    let mut model = Proto::new(bytes);
    let mut graph_bytes = None;
    while let Some((field, wire)) = model.key()? {
        match (field, wire) {
            (7, WIRE_LEN) => graph_bytes = Some(model.bytes()?),
            (8, WIRE_LEN) => {
                let mut opset = Proto::new(model.bytes()?);
                let (mut domain, mut version) = (String::new(), None);
                while let Some((f, w)) = opset.key()? {
                    match (f, w) {
                        (1, WIRE_LEN) => domain = String::from_utf8_lossy(opset.bytes()?).into_owned(),
                        (2, WIRE_VARINT) => version = Some(opset.varint()? as i64),
                        (_, w) => opset.skip(w)?,
                    }
                }
                if domain.is_empty() || domain == "ai.onnx" {
                    out.opset = version;
                }
            }
            (_, w) => model.skip(w)?,
        }
    }
    let graph_bytes = graph_bytes.ok_or("not an ONNX model: no graph")?;
    let mut graph = Proto::new(graph_bytes);
    let mut initializer_names = Vec::new();
    let (mut inputs, mut outputs) = (Vec::new(), Vec::new());
    while let Some((field, wire)) = graph.key()? {
        match (field, wire) {
            (1, WIRE_LEN) => {
                let mut node = Proto::new(graph.bytes()?);
                while let Some((f, w)) = node.key()? {
                    if (f, w) == (4, WIRE_LEN) {
                        let op = String::from_utf8_lossy(node.bytes()?).into_owned();
                        *out.ops.entry(op).or_insert(0) += 1;
                    } else {
                        node.skip(w)?;
                    }
                }
            }
            (5, WIRE_LEN) => {
                let mut tensor = Proto::new(graph.bytes()?);
                while let Some((f, w)) = tensor.key()? {
                    if (f, w) == (8, WIRE_LEN) {
                        initializer_names.push(String::from_utf8_lossy(tensor.bytes()?).into_owned());
                    } else {
                        tensor.skip(w)?;
                    }
                }
                out.initializers += 1;
            }
            (11, WIRE_LEN) => inputs.push(value_info(graph.bytes()?)?),
            (12, WIRE_LEN) => outputs.push(value_info(graph.bytes()?)?),
            (_, w) => graph.skip(w)?,
        }
    }
    out.inputs = inputs.into_iter().filter(|v| !initializer_names.contains(&v.name)).collect();
    out.outputs = outputs;
    Ok(out)
}

fn value_info(bytes: &[u8]) -> std::result::Result<ValueInfo, String> {
    let mut r = Proto::new(bytes);
    let (mut name, mut shape) = (String::new(), Vec::new());
    while let Some((f, w)) = r.key()? {
        match (f, w) {
            (1, WIRE_LEN) => name = String::from_utf8_lossy(r.bytes()?).into_owned(),
            (2, WIRE_LEN) => {
                // TypeProto.tensor_type(1).shape(2).dim(1).{dim_value(1) | dim_param(2)}
                let mut ty = Proto::new(r.bytes()?);
                while let Some((f, w)) = ty.key()? {
                    if (f, w) != (1, WIRE_LEN) {
                        ty.skip(w)?;
                        continue;
                    }
                    let mut tensor = Proto::new(ty.bytes()?);
                    while let Some((f, w)) = tensor.key()? {
                        if (f, w) != (2, WIRE_LEN) {
                            tensor.skip(w)?;
                            continue;
                        }
                        let mut dims = Proto::new(tensor.bytes()?);
                        while let Some((f, w)) = dims.key()? {
                            if (f, w) != (1, WIRE_LEN) {
                                dims.skip(w)?;
                                continue;
                            }
                            let mut dim = Proto::new(dims.bytes()?);
                            let mut value = -1;
                            while let Some((f, w)) = dim.key()? {
                                match (f, w) {
                                    (1, WIRE_VARINT) => value = dim.varint()? as i64,
                                    (_, w) => dim.skip(w)?,
                                }
                            }
                            shape.push(value);
                        }
                    }
                }
            }
            (_, w) => r.skip(w)?,
        }
    }
    Ok(ValueInfo { name, shape })
}

/// The result of `--check`.
#[derive(Debug, Clone, Serialize)]
pub struct CheckReport {
    pub onnx: PathBuf,
    pub onnxruntime: PathBuf,
    pub batch: usize,
    pub max_abs_diff: f32,
    pub tolerance: f32,
}

static ORT_ENV: OnceLock<std::result::Result<ort::environment::Environment, String>> = OnceLock::new();

/// The ONNX Runtime shared library named by `ORT_DYLIB_PATH`.
pub fn onnxruntime_from_env() -> Result<PathBuf> {
    std::env::var_os("ORT_DYLIB_PATH").map(PathBuf::from).ok_or_else(|| {
        TrainError::Config(
            "ORT_DYLIB_PATH is not set: point it at libonnxruntime.so.* from the onnxruntime PyPI wheel \
             (see README, ONNX export)"
                .into(),
        )
    })
}

/// `ORT_DYLIB_PATH` if set, else the first ONNX Runtime library found under `cache` (where
/// `scripts/setup.sh` unpacks the PyPI wheel, e.g. `.cache/ort`), searched a few levels deep.
pub fn find_onnxruntime(cache: &Path) -> Option<PathBuf> {
    if let Ok(p) = onnxruntime_from_env() {
        return Some(p);
    }
    fn walk(dir: &Path, depth: usize) -> Option<PathBuf> {
        let mut entries: Vec<PathBuf> = std::fs::read_dir(dir).ok()?.flatten().map(|e| e.path()).collect();
        entries.sort();
        for p in &entries {
            let name = p.file_name().and_then(|n| n.to_str()).unwrap_or("");
            let lib = name.starts_with("libonnxruntime.so")
                || (name.starts_with("libonnxruntime") && name.ends_with(".dylib"))
                || name == "onnxruntime.dll";
            if lib && !name.contains("providers") && p.is_file() {
                return Some(p.clone());
            }
        }
        if depth == 0 {
            return None;
        }
        entries.iter().filter(|p| p.is_dir()).find_map(|p| walk(p, depth - 1))
    }
    walk(cache, 6)
}

/// The one ONNX Runtime environment of the process, from the library at `path` (the first
/// library loaded stays loaded: ONNX Runtime cannot be unloaded).
pub(crate) fn ort_env(path: &Path) -> Result<&'static ort::environment::Environment> {
    if !path.is_file() {
        return Err(TrainError::invalid(path, "ONNX Runtime library: no such file"));
    }
    let env = ORT_ENV.get_or_init(|| {
        ort::init_from(path)
            .map_err(|e| e.to_string())?
            .with_name("matmap")
            .build()
            .map_err(|e| e.to_string())
    });
    match env {
        Ok(env) => Ok(env),
        Err(e) => Err(TrainError::invalid(path, format!("loading ONNX Runtime: {e}"))),
    }
}

/// Runs the exported model with ONNX Runtime on the export batch and compares its logits with
/// the Burn forward of the same checkpoint; fails above [`CHECK_TOLERANCE`].
pub fn check_with_onnxruntime(
    checkpoint_dir: &Path,
    onnx: &Path,
    batch: usize,
    device: &Device,
) -> Result<CheckReport> {
    check_with_onnxruntime_library(&onnxruntime_from_env()?, checkpoint_dir, onnx, batch, device)
}

/// [`check_with_onnxruntime`] with the ONNX Runtime library given explicitly.
pub fn check_with_onnxruntime_library(
    lib: &Path,
    checkpoint_dir: &Path,
    onnx: &Path,
    batch: usize,
    device: &Device,
) -> Result<CheckReport> {
    if matmap_model::yolo::is_detector_checkpoint(checkpoint_dir) {
        return crate::detector::export::check_detector_with_onnxruntime_library(
            lib,
            checkpoint_dir,
            onnx,
            batch,
            device,
        );
    }
    let env = ort_env(lib)?;
    let lib = lib.to_path_buf();
    let (model, meta, _) = load_checkpoint(checkpoint_dir, device)?;
    let (rgb, depth) = check_inputs(&meta.input, batch, device);
    let to_nd = |t: &Tensor<4>| -> Result<ndarray::Array4<f32>> {
        let [n, c, h, w] = t.dims();
        let v = t
            .clone()
            .into_data()
            .convert::<f32>()
            .try_to_vec::<f32>()
            .map_err(|e| TrainError::Config(format!("{e:?}")))?;
        ndarray::Array4::from_shape_vec((n, c, h, w), v).map_err(|e| TrainError::Config(e.to_string()))
    };
    let (rgb_nd, depth_nd) = (to_nd(&rgb)?, to_nd(&depth)?);
    let expected = logits_vec(model.forward(rgb, depth).logits)?;

    let ort_err = |e: ort::Error| TrainError::invalid(onnx, format!("onnxruntime: {e}"));
    let mut session =
        ort::session::Session::builder(env).map_err(ort_err)?.commit_from_file(onnx).map_err(ort_err)?;
    let rgb_v = ort::value::TensorRef::from_array_view(&rgb_nd).map_err(ort_err)?;
    let depth_v = ort::value::TensorRef::from_array_view(&depth_nd).map_err(ort_err)?;
    let n_inputs = session.inputs().len();
    let outputs = match (n_inputs, meta.config.arch) {
        // By name: the check also holds the export to its documented input names.
        (2, _) => session.run(ort::inputs![RGB_INPUT => rgb_v, DEPTH_INPUT => depth_v]),
        (1, Architecture::DepthOnly) => session.run(ort::inputs![DEPTH_INPUT => depth_v]),
        (1, _) => session.run(ort::inputs![RGB_INPUT => rgb_v]),
        (n, _) => return Err(TrainError::invalid(onnx, format!("expected 1 or 2 graph inputs, found {n}"))),
    }
    .map_err(ort_err)?;
    let (_, got) = outputs[LOGITS_OUTPUT].try_extract_tensor::<f32>().map_err(ort_err)?;
    if got.len() != expected.len() {
        return Err(TrainError::invalid(
            onnx,
            format!("onnxruntime gave {} logits, Burn {}", got.len(), expected.len()),
        ));
    }
    let max_abs_diff = got.iter().zip(&expected).map(|(a, b)| (a - b).abs()).fold(0.0f32, f32::max);
    check_report(onnx, &lib, batch, max_abs_diff)
}

/// The verdict of a `--check`: the report, or an error naming `onnx` when the largest difference
/// is NaN or above [`CHECK_TOLERANCE`].
pub(crate) fn check_report(onnx: &Path, lib: &Path, batch: usize, max_abs_diff: f32) -> Result<CheckReport> {
    if max_abs_diff.is_nan() || max_abs_diff > CHECK_TOLERANCE {
        return Err(TrainError::invalid(
            onnx,
            format!("ONNX Runtime and Burn differ: max abs diff {max_abs_diff:e} > {CHECK_TOLERANCE:e}"),
        ));
    }
    Ok(CheckReport {
        onnx: onnx.to_path_buf(),
        onnxruntime: lib.to_path_buf(),
        batch,
        max_abs_diff,
        tolerance: CHECK_TOLERANCE,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn onnxruntime_is_found_in_an_unpacked_wheel_but_not_its_providers() {
        let tmp = tempfile::tempdir().unwrap();
        let capi = tmp.path().join("wheel/onnxruntime/capi");
        std::fs::create_dir_all(&capi).unwrap();
        std::fs::write(capi.join("libonnxruntime_providers_shared.so"), b"").unwrap();
        let lib = capi.join("libonnxruntime.so.1.32.0");
        std::fs::write(&lib, b"").unwrap();
        let found = find_onnxruntime(tmp.path());
        match onnxruntime_from_env() {
            // ORT_DYLIB_PATH wins when it is set (as in an environment prepared for --check).
            Ok(env) => assert_eq!(found, Some(env)),
            Err(_) => {
                assert_eq!(found, Some(lib));
                assert_eq!(find_onnxruntime(&tmp.path().join("wheel/onnxruntime/missing")), None);
            }
        }
    }
}
