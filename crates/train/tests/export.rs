//! ONNX export of checkpoint folders: the file is written, its graph has the expected inputs
//! (batch axis dynamic), output and operators, and the report carries Burn's reference logits.
//! The comparison with ONNX Runtime needs its shared library: it runs here when the wheel that
//! scripts/setup.sh unpacks is in .cache/ort (at the traced batch and at another), and in
//! scripts/check-onnx.sh.

use std::path::Path;

use burn::tensor::Device;
use matmap_model::{Architecture, MaterialModelConfig};
use matmap_train::export::{export_checkpoint, inspect_onnx};

fn tiny(arch: Architecture) -> (MaterialModelConfig, matmap_data::crops::CropConfig) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let mut crops = matmap_data::crops::CropConfig::load(&root.join("configs/crops-tiny.toml")).unwrap();
    crops.crop_size = 32;
    let mut model = MaterialModelConfig::load_toml(&root.join("configs/model/cafn-tiny-64.toml")).unwrap();
    model.arch = arch;
    model.input = matmap_train::config::input_spec(&crops);
    (model, crops)
}

fn checkpoint(dir: &Path, arch: Architecture) {
    let (config, crops) = tiny(arch);
    let device = Device::flex();
    device.seed(3);
    let model = config.init(&device).unwrap();
    let training = serde_json::json!({ "crops": crops, "data_format": "washington" });
    matmap_model::checkpoint::save(dir, &model, &config, training).unwrap();
}

#[test]
fn cafn_exports_with_two_dynamic_batch_inputs_and_the_logits_output() {
    let tmp = tempfile::tempdir().unwrap();
    let ckpt = tmp.path().join("ckpt");
    checkpoint(&ckpt, Architecture::Cafn);
    let onnx = tmp.path().join("out/cafn.onnx");
    let report = export_checkpoint(&ckpt, &onnx, 2, &Device::flex()).unwrap();
    let bytes = std::fs::read(&onnx).unwrap();
    assert_eq!(report.bytes, bytes.len());
    let graph = inspect_onnx(&bytes).unwrap();
    assert_eq!(graph, report.graph);
    assert_eq!(graph.opset, Some(18));
    let shapes: Vec<_> = graph.inputs.iter().map(|v| v.shape.clone()).collect();
    assert_eq!(shapes, vec![vec![-1, 3, 32, 32], vec![-1, 1, 32, 32]]);
    let names: Vec<&str> = graph.inputs.iter().map(|v| v.name.as_str()).collect();
    assert_eq!(names, ["rgb", "depth"]);
    assert_eq!(graph.outputs.len(), 1);
    assert_eq!(graph.outputs[0].shape, vec![-1, 10]);
    assert_eq!(graph.outputs[0].name, "logits");
    // Renaming is all or nothing: a wrong count of names is refused.
    let err = matmap_train::onnx_names::rename_io(&bytes, &["rgb"], &["logits"]).unwrap_err();
    assert!(err.contains("2 inputs and 1 outputs"), "{err}");
    for op in ["Conv", "Sigmoid", "Relu"] {
        assert!(graph.ops.contains_key(op), "no {op} in {:?}", graph.ops);
    }
    assert!(graph.initializers > 20);
    assert_eq!(report.reference_logits.len(), 2 * 10);
    assert!(report.reference_logits.iter().all(|v| v.is_finite()));
    // Traced at batch 2, run by ONNX Runtime at 2, 1 and 5.
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    if let Some(lib) = matmap_train::export::find_onnxruntime(&root.join(".cache/ort")) {
        for batch in [2, 1, 5] {
            let check = matmap_train::export::check_with_onnxruntime_library(
                &lib,
                &ckpt,
                &onnx,
                batch,
                &Device::flex(),
            )
            .unwrap();
            assert!(check.max_abs_diff <= 1e-4, "batch {batch}: {check:?}");
        }
    }
    // What the rewrite cannot vouch for is refused: a model without a graph.
    assert!(matmap_train::onnx_batch::dynamic_batch(b"\x08\x01", 2).unwrap_err().contains("no graph"));
}

#[test]
fn single_modality_model_keeps_only_its_input_and_bad_paths_are_errors() {
    let tmp = tempfile::tempdir().unwrap();
    let ckpt = tmp.path().join("rgb");
    checkpoint(&ckpt, Architecture::RgbOnly);
    let report = export_checkpoint(&ckpt, &tmp.path().join("rgb.onnx"), 1, &Device::flex()).unwrap();
    assert!(!report.graph.inputs.is_empty());
    assert_eq!(report.graph.inputs[0].shape, vec![-1, 3, 32, 32]);
    assert_eq!(report.graph.inputs[0].name, "rgb");
    assert!(!report.graph.ops.contains_key("Sigmoid"), "no fusion gates in rgb_only: {:?}", report.graph.ops);

    let err = export_checkpoint(&tmp.path().join("missing"), &tmp.path().join("x.onnx"), 1, &Device::flex())
        .unwrap_err()
        .to_string();
    assert!(err.contains("missing"), "{err}");
    assert!(inspect_onnx(b"\x08\x01").unwrap_err().contains("no graph"));
}

/// A detector of tiny widths from the shipped tiny config, randomly initialised.
fn detector_checkpoint(dir: &Path, input_size: usize, seed: u64) -> matmap_model::yolo::YoloConfig {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let mut config = matmap_model::yolo::YoloConfig::load(root.join("configs/model/yolo-tiny.toml")).unwrap();
    config.input_size = input_size;
    config.width_multiple = 0.0625;
    config.classes.truncate(3);
    let device = Device::flex();
    device.seed(seed);
    matmap_model::yolo::checkpoint::save(dir, &config.init(&device), &config, serde_json::json!({})).unwrap();
    config
}

#[test]
fn detector_exports_one_image_input_and_the_three_head_maps() {
    let tmp = tempfile::tempdir().unwrap();
    let ckpt = tmp.path().join("det");
    detector_checkpoint(&ckpt, 64, 5);
    let onnx = tmp.path().join("det.onnx");
    let report = export_checkpoint(&ckpt, &onnx, 2, &Device::flex()).unwrap();
    assert_eq!(report.architecture, "yolov5");
    let graph = inspect_onnx(&std::fs::read(&onnx).unwrap()).unwrap();
    assert_eq!(graph, report.graph);
    let inputs: Vec<_> = graph.inputs.iter().map(|v| v.shape.clone()).collect();
    assert_eq!(inputs, vec![vec![-1, 3, 64, 64]]);
    assert_eq!(graph.inputs[0].name, "images");
    let names: Vec<&str> = graph.outputs.iter().map(|v| v.name.as_str()).collect();
    assert_eq!(names, ["predictions_p3", "predictions_p4", "predictions_p5"]);
    let outputs: Vec<_> = graph.outputs.iter().map(|v| v.shape.clone()).collect();
    // Strides 8, 16, 32; 3 anchors; 5 + 3 classes; anchor-major [N, A, 5 + C, H, W].
    assert_eq!(outputs, vec![vec![-1, 3, 8, 8, 8], vec![-1, 3, 8, 4, 4], vec![-1, 3, 8, 2, 2]]);
    for op in ["Conv", "Sigmoid", "Mul", "MaxPool", "Resize", "Concat", "Reshape"] {
        assert!(graph.ops.contains_key(op), "no {op} in {:?}", graph.ops);
    }
    let expected_values = 2 * 3 * 8 * (64 + 16 + 4);
    assert_eq!(report.reference_logits.len(), expected_values);
    assert!(report.reference_logits.iter().all(|v| v.is_finite()));

    // With ONNX Runtime at hand (ORT_DYLIB_PATH, or the wheel scripts/check-onnx.sh unpacks),
    // the exported graph must reproduce Burn's forward.
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    if let Some(lib) = matmap_train::export::find_onnxruntime(&root.join(".cache/ort")) {
        let check =
            matmap_train::export::check_with_onnxruntime_library(&lib, &ckpt, &onnx, 2, &Device::flex())
                .unwrap();
        assert!(check.max_abs_diff <= 1e-4, "{check:?}");
        // The batch axis is dynamic: other batches run too.
        for batch in [1, 3] {
            let c = matmap_train::export::check_with_onnxruntime_library(
                &lib,
                &ckpt,
                &onnx,
                batch,
                &Device::flex(),
            )
            .unwrap();
            assert!(c.max_abs_diff <= 1e-4, "batch {batch}: {c:?}");
        }
        let (lo, hi) =
            report.reference_logits.iter().fold((f32::MAX, f32::MIN), |(l, h), &v| (l.min(v), h.max(v)));
        eprintln!(
            "onnxruntime {}: max abs diff {:e}, outputs in [{lo}, {hi}]",
            lib.display(),
            check.max_abs_diff
        );
        // The check compares values: another detector's weights behind the same graph fail it.
        let other = tmp.path().join("other");
        detector_checkpoint(&other, 64, 6);
        let err =
            matmap_train::export::check_with_onnxruntime_library(&lib, &other, &onnx, 2, &Device::flex())
                .unwrap_err()
                .to_string();
        assert!(err.contains("differ"), "{err}");
    }
}
