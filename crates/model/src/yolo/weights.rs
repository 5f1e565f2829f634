//! Weights in Ultralytics YOLOv5 naming: import of a YOLOv5 `state_dict` saved as `.safetensors`
//! or `.pt`/`.pth` (burn-store, pure Rust), and export of our weights under those names (for
//! parity checks against PyTorch). The paper builds on COCO-pretrained YOLOv5 (§III-A, §IV).
//!
//! YOLOv5 numbers its layers `model.<i>.…` (yolov5*.yaml order); the layers without parameters
//! (Upsample 11 and 15, Concat 12, 16, 19 and 22) leave gaps. Inside a layer the names are the
//! same as ours (`cv1`, `m.0`, `conv`, `bn`), so one prefix rule per layer maps a whole tree;
//! BatchNorm `weight`/`bias` become `gamma`/`beta` through burn-store's PyTorch adapter.
//! A pickled Ultralytics checkpoint (`{'model': DetectionModel}`) is not a plain state dict:
//! save `model.state_dict()` first.

use std::path::Path;

use burn::store::{
    BurnToPyTorchAdapter, ModuleSnapshot, ModuleStore, PyTorchToBurnAdapter, PytorchStore, SafetensorsStore,
};

use super::anchors::AnchorSet;
use crate::init::{InitReport, LoadedPart};

use super::error::YoloError;
use super::model::Yolo;

/// YOLOv5 layer index → our module path.
const LAYERS: [(usize, &str); 19] = [
    (0, "backbone.stem"),
    (1, "backbone.down2"),
    (2, "backbone.c3_2"),
    (3, "backbone.down3"),
    (4, "backbone.c3_3"),
    (5, "backbone.down4"),
    (6, "backbone.c3_4"),
    (7, "backbone.down5"),
    (8, "backbone.c3_5"),
    (9, "backbone.sppf"),
    (10, "neck.lateral5"),
    (13, "neck.td4"),
    (14, "neck.lateral4"),
    (17, "neck.td3"),
    (18, "neck.down3"),
    (20, "neck.bu4"),
    (21, "neck.down4"),
    (23, "neck.bu5"),
    (24, "detect"),
];

/// Tensors of a YOLOv5 state dict that carry no weights of ours: BatchNorm's step counter and
/// the Detect anchor buffers (anchors come from the config).
fn is_ignorable(key: &str) -> bool {
    key.ends_with("num_batches_tracked") || key.ends_with(".anchors") || key.ends_with("anchor_grid")
}

/// Our path of the Detect head's per-scale output convolutions, whose width is
/// `anchors × (5 + classes)`.
const HEAD_CONVS: &str = "detect.m.";

/// What an import did.
#[derive(Debug, Clone, PartialEq)]
pub struct ImportReport {
    /// Tensors loaded.
    pub applied: usize,
    /// Source tensors ignored on purpose (BN counters, anchor buffers).
    pub ignored: Vec<String>,
}

fn weights_error(path: &Path, message: impl Into<String>) -> YoloError {
    YoloError::Weights { path: path.into(), message: message.into() }
}

/// Applies `store` to `model` and checks the result: every tensor of ours loaded with its shape,
/// nothing unexpected left over, and the file's Detect anchors (if it has them) equal to the
/// config's.
fn import<S>(
    model: &mut Yolo,
    mut store: S,
    path: &Path,
    anchors: &AnchorSet,
) -> Result<ImportReport, YoloError>
where
    S: ModuleStore,
    S::Error: std::fmt::Display,
{
    let result = model.load_from(&mut store).map_err(|e| weights_error(path, e.to_string()))?;
    let skipped = result.skipped.clone();
    if !result.errors.is_empty() {
        let list: Vec<String> = result.errors.iter().map(|e| e.to_string()).collect();
        return Err(weights_error(path, format!("tensors do not fit: {}", list.join("; "))));
    }
    if !result.missing.is_empty() {
        let list: Vec<&str> = result.missing.iter().map(|(p, _)| p.as_str()).collect();
        return Err(weights_error(path, format!("missing tensors: {}", list.join(", "))));
    }
    let (mut ignored, unexpected): (Vec<String>, Vec<String>) =
        result.unused.into_iter().partition(|k| is_ignorable(k));
    // Filtered out by the caller (a class head of another width): left out of the file on purpose.
    ignored.extend(skipped);
    if !unexpected.is_empty() {
        return Err(weights_error(path, format!("unexpected tensors: {}", unexpected.join(", "))));
    }
    check_anchors(&mut store, path, anchors)?;
    Ok(ImportReport { applied: result.applied.len(), ignored })
}

/// YOLOv5 keeps its anchors as the Detect buffer `model.24.anchors`, `[3, 3, 2]` in grid units
/// of each scale. Weights trained with other anchors would decode to wrong boxes, so a file whose
/// anchors differ from the config's is refused.
fn check_anchors<S>(store: &mut S, path: &Path, anchors: &AnchorSet) -> Result<(), YoloError>
where
    S: ModuleStore,
    S::Error: std::fmt::Display,
{
    let Some(tensor) = store.get_tensor("detect.anchors").map_err(|e| weights_error(path, e.to_string()))?
    else {
        return Ok(());
    };
    let values = burn::store::bridge::to_data(tensor)
        .map_err(|e| weights_error(path, e.to_string()))?
        .try_into_vec_as::<f32>()
        .map_err(|e| weights_error(path, format!("model.24.anchors: {e:?}")))?;
    let levels = anchors.levels();
    let per = anchors.per_level();
    let ours: Vec<f32> =
        (0..levels).flat_map(|l| (0..per).flat_map(move |a| anchors.grid_units(l, a))).collect();
    let same = values.len() == ours.len()
        && values.iter().zip(&ours).all(|(f, o)| (f - o).abs() <= 1e-3 * o.abs().max(1.0));
    if same {
        Ok(())
    } else {
        Err(weights_error(
            path,
            format!(
                "model.24.anchors {values:?} (grid units) differ from the config's {ours:?}; \
                 set `anchors`, `anchor_reference_size` and `input_size` to the ones the weights \
                 were trained with"
            ),
        ))
    }
}

/// The output width of the file's first Detect convolution (`model.24.m.0.weight`), if it has
/// one.
fn head_width(path: &Path) -> Result<Option<usize>, YoloError> {
    let key = "model.24.m.0.weight";
    let shape =
        |t: Option<&burn::store::burn_pack::Tensor>| t.and_then(|t| t.shape.to_vec().first().copied());
    match path.extension().and_then(|e| e.to_str()).unwrap_or("") {
        "safetensors" => {
            let mut store = SafetensorsStore::from_file(path).map_indices_contiguous(false);
            let t = store.get_tensor(key).map_err(|e| weights_error(path, e.to_string()))?;
            Ok(shape(t))
        }
        "pt" | "pth" => {
            let mut store = PytorchStore::from_file(path).map_indices_contiguous(false);
            let t = store.get_tensor(key).map_err(|e| weights_error(path, e.to_string()))?;
            Ok(shape(t))
        }
        _ => Ok(None),
    }
}

impl Yolo {
    /// Loads a YOLOv5 state dict (`.safetensors`, `.pt` or `.pth`) into this detector built
    /// with `anchors` ([`YoloConfig::anchor_set`](super::YoloConfig::anchor_set)). Every one of
    /// our tensors must be present with the right shape (so the class count and the model size
    /// must match the config), anything else in the file is an error too except BN step
    /// counters and anchor buffers, and the file's anchors, when present, must be the config's.
    /// After an error the detector may hold some of the file's tensors: discard it.
    pub fn load_yolov5_weights(
        &mut self,
        path: impl AsRef<Path>,
        anchors: &AnchorSet,
    ) -> Result<ImportReport, YoloError> {
        self.load_yolov5(path.as_ref(), anchors, false)
    }

    /// Initialises this detector from a YOLOv5 state dict for training (`matmap train --init`):
    /// as [`load_yolov5_weights`](Self::load_yolov5_weights), except that when the file's class
    /// count differs from ours (COCO's 80 classes, say) the Detect head's three output
    /// convolutions keep their fresh initialisation and the file's are reported as ignored.
    /// Everything else must match: the model size (width and depth multiples), the anchors.
    pub fn init_from_yolov5(&mut self, path: &Path, anchors: &AnchorSet) -> Result<InitReport, YoloError> {
        let ours = self.detect.m[0].weight.val().dims()[0];
        let theirs = head_width(path)?;
        let per_anchor = anchors.per_level().max(1);
        let reinit_head = theirs.is_some_and(|w| w != ours);
        let r = self.load_yolov5(path, anchors, reinit_head)?;
        let mut notes = Vec::new();
        let mut reinitialised = Vec::new();
        if let Some(w) = theirs.filter(|_| reinit_head) {
            let file_classes = (w / per_anchor).saturating_sub(5);
            notes.push(format!(
                "the file's Detect head predicts {file_classes} classes, ours {}: its output convolutions \
                 model.24.m.0-2 are not loaded",
                (ours / per_anchor).saturating_sub(5)
            ));
            reinitialised.push("detect.m".to_string());
        }
        Ok(InitReport {
            file: path.to_path_buf(),
            layout: "yolov5".into(),
            loaded: vec![LoadedPart { module: "detector".into(), tensors: r.applied }],
            reinitialised,
            ignored: r.ignored,
            notes,
        })
    }

    fn load_yolov5(
        &mut self,
        path: &Path,
        anchors: &AnchorSet,
        skip_head: bool,
    ) -> Result<ImportReport, YoloError> {
        if !path.is_file() {
            return Err(weights_error(path, "no such file"));
        }
        let keep: fn(&str, &str) -> bool =
            if skip_head { |p, _| !p.starts_with(HEAD_CONVS) } else { |_, _| true };
        match path.extension().and_then(|e| e.to_str()).unwrap_or("") {
            "safetensors" => {
                let mut store = SafetensorsStore::from_file(path)
                    .with_from_adapter(PyTorchToBurnAdapter)
                    .map_indices_contiguous(false)
                    .allow_partial(true)
                    .with_predicate(keep);
                for (i, ours) in LAYERS {
                    store = store.with_key_remapping(format!(r"^model\.{i}\."), format!("{ours}."));
                }
                import(self, store, path, anchors)
            }
            "pt" | "pth" => {
                let mut store = PytorchStore::from_file(path)
                    .map_indices_contiguous(false)
                    .allow_partial(true)
                    .with_predicate(keep);
                for (i, ours) in LAYERS {
                    store = store.with_key_remapping(format!(r"^model\.{i}\."), format!("{ours}."));
                }
                import(self, store, path, anchors)
            }
            other => Err(weights_error(
                path,
                format!("unknown weight format `.{other}` (expected .safetensors, .pt or .pth)"),
            )),
        }
    }

    /// Saves the weights as a `.safetensors` state dict in YOLOv5 naming (`model.<i>.…`,
    /// BatchNorm `weight`/`bias`), written to a temporary file and renamed into place.
    pub fn save_yolov5_safetensors(&self, path: impl AsRef<Path>) -> Result<(), YoloError> {
        let path = path.as_ref();
        let tmp = path.with_extension("safetensors.tmp");
        let mut store = SafetensorsStore::from_file(&tmp).with_to_adapter(BurnToPyTorchAdapter);
        for (i, ours) in LAYERS {
            store =
                store.with_key_remapping(format!(r"^{}\.", ours.replace('.', r"\.")), format!("model.{i}."));
        }
        self.save_into(&mut store).map_err(|e| weights_error(&tmp, e.to_string()))?;
        std::fs::rename(&tmp, path).map_err(|e| YoloError::io(path, e))
    }
}

#[cfg(test)]
mod tests {
    use super::super::config::YoloConfig;
    use burn::tensor::{Device, Distribution, Tensor};

    fn tiny() -> YoloConfig {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/model");
        let mut c = YoloConfig::load(root.join("yolo-tiny.toml")).unwrap();
        c.input_size = 64;
        c
    }

    /// Tensor names in a safetensors header (8-byte little-endian length, then JSON).
    fn safetensors_keys(path: &std::path::Path) -> Vec<String> {
        let bytes = std::fs::read(path).unwrap();
        let n = u64::from_le_bytes(bytes[..8].try_into().unwrap()) as usize;
        let header: serde_json::Map<String, serde_json::Value> =
            serde_json::from_slice(&bytes[8..8 + n]).unwrap();
        header.keys().filter(|k| *k != "__metadata__").cloned().collect()
    }

    #[test]
    fn export_uses_yolov5_names_and_import_restores_outputs() {
        let device = Device::flex();
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("w.safetensors");
        let c = tiny();
        let a = c.init(&device);
        a.save_yolov5_safetensors(&file).unwrap();
        let keys = safetensors_keys(&file);
        for k in [
            "model.0.conv.weight",
            "model.0.bn.weight",
            "model.2.m.0.cv1.conv.weight",
            "model.9.cv2.bn.running_var",
            "model.17.cv3.bn.bias",
            "model.24.m.2.bias",
        ] {
            assert!(keys.iter().any(|x| x == k), "{k} not in {keys:?}");
        }
        assert!(keys.iter().all(|k| k.starts_with("model.")), "{keys:?}");

        let mut b = c.init(&device);
        let report = b.load_yolov5_weights(&file, &c.anchor_set()).unwrap();
        assert_eq!(report.applied, keys.len());
        let x = Tensor::<4>::random([1, 3, 64, 64], Distribution::Uniform(0.0, 1.0), &device);
        for (ya, yb) in a.forward(x.clone()).into_iter().zip(b.forward(x)) {
            let diff: f32 = (ya - yb).abs().max().into_scalar();
            assert!(diff < 1e-5, "{diff}");
        }
    }

    #[test]
    fn a_class_count_mismatch_is_a_named_error() {
        let device = Device::flex();
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("w.safetensors");
        tiny().init(&device).save_yolov5_safetensors(&file).unwrap();
        let mut c = tiny();
        c.classes.pop();
        let err = c.init(&device).load_yolov5_weights(&file, &c.anchor_set()).unwrap_err().to_string();
        assert!(err.contains("w.safetensors") && err.contains("detect.m.0"), "{err}");
        let err = c
            .init(&device)
            .load_yolov5_weights(dir.path().join("none.pt"), &c.anchor_set())
            .unwrap_err()
            .to_string();
        assert!(err.contains("none.pt") && err.contains("no such file"), "{err}");
    }

    /// Named f32 tensors of a safetensors file (8-byte little-endian header length, JSON
    /// header with dtype/shape/data_offsets, then the raw data).
    fn read_f32_safetensors(path: &std::path::Path) -> Vec<(String, Vec<usize>, Vec<f32>)> {
        let bytes = std::fs::read(path).unwrap();
        let n = u64::from_le_bytes(bytes[..8].try_into().unwrap()) as usize;
        let header: serde_json::Map<String, serde_json::Value> =
            serde_json::from_slice(&bytes[8..8 + n]).unwrap();
        let data = &bytes[8 + n..];
        header
            .into_iter()
            .filter(|(k, _)| k != "__metadata__")
            .map(|(k, v)| {
                assert_eq!(v["dtype"], "F32", "{k}");
                let shape = v["shape"].as_array().unwrap().iter();
                let shape: Vec<usize> = shape.map(|d| d.as_u64().unwrap() as usize).collect();
                let off = v["data_offsets"].as_array().unwrap();
                let (a, b) = (off[0].as_u64().unwrap() as usize, off[1].as_u64().unwrap() as usize);
                let values =
                    data[a..b].chunks_exact(4).map(|c| f32::from_le_bytes(c.try_into().unwrap())).collect();
                (k, shape, values)
            })
            .collect()
    }

    #[test]
    fn pytorch_state_dict_gives_pytorch_outputs() {
        // Fixture from scripts/parity_yolo.py: a PyTorch YOLOv5 graph with the tiny config,
        // random weights and BN statistics, eval mode, 64 px input.
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("src/yolo/testdata");
        let device = Device::flex();
        let c = tiny();
        let mut model = c.init(&device);
        let pt = dir.join("yolo_tiny_state.pt");
        let report = model.load_yolov5_weights(&pt, &c.anchor_set()).unwrap();
        assert!(report.ignored.iter().any(|k| k == "detect.anchors"));
        assert!(report.ignored.iter().any(|k| k.ends_with("num_batches_tracked")));
        // The fixture's anchors are the config's scaled to 64 px; at 128 px they differ.
        let mut other = tiny();
        other.input_size = 128;
        let err = other.init(&device).load_yolov5_weights(&pt, &other.anchor_set()).unwrap_err().to_string();
        assert!(err.contains("model.24.anchors") && err.contains("yolo_tiny_state.pt"), "{err}");
        let io = read_f32_safetensors(&dir.join("yolo_tiny_io.safetensors"));
        let get = |name: &str| io.iter().find(|(k, _, _)| k == name).unwrap().clone();
        let (_, shape, x) = get("input");
        let x = Tensor::<4>::from_data(
            burn::tensor::TensorData::new(x, [shape[0], shape[1], shape[2], shape[3]]),
            &device,
        );
        let outputs = model.forward(x);
        for (out, name) in outputs.into_iter().zip(["p3", "p4", "p5"]) {
            let (_, shape, want) = get(name);
            assert_eq!(out.dims().to_vec(), shape, "{name}");
            let got = out.into_data().try_to_vec::<f32>().unwrap();
            let scale = want.iter().fold(0.0f32, |m, v| m.max(v.abs()));
            let worst = got.iter().zip(&want).fold(0.0f32, |m, (g, w)| m.max((g - w).abs()));
            eprintln!("{name}: max |diff| {worst:e}, max |value| {scale}");
            assert!(worst <= 1e-4 * scale.max(1.0), "{name}: max |diff| {worst} (scale {scale})");
        }
    }

    #[test]
    fn init_from_yolov5_keeps_a_fresh_head_for_another_class_count() {
        // The fixture of scripts/parity_yolo.py has the tiny config's 22 classes, as COCO's
        // yolov5s.pt has 80 where ours differ.
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("src/yolo/testdata");
        let pt = dir.join("yolo_tiny_state.pt");
        let device = Device::flex();
        let same = tiny();
        let mut full = same.init(&device);
        let r = full.init_from_yolov5(&pt, &same.anchor_set()).unwrap();
        assert!(r.reinitialised.is_empty() && r.notes.is_empty(), "{r:?}");
        let all = r.tensors_loaded();

        let mut fewer = tiny();
        fewer.classes.truncate(2);
        let mut model = fewer.init(&device);
        let fresh_head = model.detect.m[1].weight.val().into_data();
        let r = model.init_from_yolov5(&pt, &fewer.anchor_set()).unwrap();
        assert_eq!(r.reinitialised, ["detect.m"]);
        assert_eq!(r.tensors_loaded(), all - 6, "three head convs, weight and bias each");
        for i in 0..3 {
            for p in ["weight", "bias"] {
                let key = format!("detect.m.{i}.{p}");
                assert!(r.ignored.contains(&key), "{key} not in {:?}", r.ignored);
            }
        }
        assert!(r.notes[0].contains("22 classes, ours 2"), "{:?}", r.notes);
        // The head kept its fresh weights; the stem took the file's.
        assert_eq!(model.detect.m[1].weight.val().into_data(), fresh_head);
        assert_eq!(
            model.backbone.stem.conv.weight.val().into_data(),
            full.backbone.stem.conv.weight.val().into_data()
        );
        // A file of another model size is still an error naming the tensors.
        let mut wider = tiny();
        wider.width_multiple *= 2.0;
        let err = wider.init(&device).init_from_yolov5(&pt, &wider.anchor_set()).unwrap_err().to_string();
        assert!(err.contains("yolo_tiny_state.pt") && err.contains("backbone.stem"), "{err}");
    }
}
