//! Inference-time BatchNorm folding (`fuse_for_inference`): the folded model computes the
//! eval-mode output of the unfused one, on weights and running statistics far from BatchNorm's
//! identity initialisation.

mod common;

use std::path::PathBuf;

use burn::store::burn_pack::Tensor as PackTensor;
use burn::store::{BurnToPyTorchAdapter, ModuleSnapshot, PyTorchToBurnAdapter};
use burn::tensor::{DType, Device, Distribution, Tensor, TensorData};
use common::parity;
use matmap_model::material::{Architecture, MaterialModel, MaterialModelConfig};
use matmap_model::resnet::{ResNet, ResNetConfig, ResNetDepth};

fn values<const D: usize>(t: Tensor<D>) -> Vec<f32> {
    t.into_data().convert::<f32>().try_into_vec::<f32>().unwrap()
}

/// Every parameter and running statistic drawn from the parity generator (BatchNorm scales and
/// variances in [0.5, 1.5), shifts and means in [-0.2, 0.2)), keyed by PyTorch names (BatchNorm
/// `weight`/`bias`), which is what the generator's ranges are written for.
fn randomise<M: ModuleSnapshot>(model: &mut M) {
    let drawn: Vec<PackTensor> = model
        .collect(None, Some(Box::new(BurnToPyTorchAdapter)), false)
        .into_iter()
        .map(|t| {
            let shape = t.shape.to_vec();
            let data = TensorData::new(parity::draw(&t.name, &shape), shape.clone());
            PackTensor::new(t.name.clone(), DType::F32, shape, t.param_id, data.into_bytes())
        })
        .collect();
    let n = drawn.len();
    let result = model.apply(drawn, None, Some(Box::new(PyTorchToBurnAdapter)), false);
    assert!(result.errors.is_empty() && result.missing.is_empty(), "{result:?}");
    assert_eq!(result.applied.len(), n);
}

fn assert_close(name: &str, fused: Vec<f32>, eval: Vec<f32>) {
    let err = parity::relative_error(&fused, &eval);
    assert!(err < 1e-4, "{name}: folded vs eval-mode relative error {err:e}");
    // Guards against a vacuous pass on outputs that are all zero.
    assert!(eval.iter().any(|v| v.abs() > 1e-3), "{name}: degenerate reference");
}

fn bn_keys(model: &impl ModuleSnapshot) -> Vec<String> {
    model.collect(None, None, false).into_iter().map(|t| t.name).filter(|n| n.contains("bn")).collect()
}

fn assert_features_agree(model: ResNet, x: Tensor<4>, what: &str) {
    let eval = model.features(x.clone()).levels;
    let fused = model.fuse_for_inference();
    assert!(fused.is_fused());
    assert!(bn_keys(&fused).is_empty(), "{what}: BatchNorm left after folding: {:?}", bn_keys(&fused));
    for (i, (f, e)) in fused.features(x).levels.into_iter().zip(eval).enumerate() {
        assert_close(&format!("{what} F{}", i + 1), values(f), values(e));
    }
}

#[test]
fn folded_resnet18_still_matches_torchvision() {
    let device = Device::flex();
    let mut model = ResNetConfig::new(ResNetDepth::ResNet18).with_dilated(false).with_fc(1000).init(&device);
    let dir = tempfile::tempdir().unwrap();
    let weights = dir.path().join("resnet18.safetensors");
    parity::write_safetensors(&weights, &parity::generated_state(&model));
    model.load_torchvision(&weights).unwrap();
    let fused = model.fuse_for_inference();
    let fixture =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/resnet18_parity_64.safetensors");
    let outputs = parity::read_safetensors(&fixture);
    for (name, err) in parity::compare_outputs(&fused, &outputs, 64, &device) {
        assert!(err < 1e-4, "{name}: folded model vs torchvision relative error {err:e}");
    }
}

#[test]
fn folded_backbones_match_eval_mode() {
    let device = Device::flex();
    for (depth, dilated, channels) in [
        (ResNetDepth::ResNet18, true, 3),
        (ResNetDepth::ResNet50, true, 1),
        (ResNetDepth::ResNet50, false, 3),
    ] {
        let config = ResNetConfig::new(depth)
            .with_width_multiplier(0.125)
            .with_dilated(dilated)
            .with_in_channels(channels);
        let mut model = config.init(&device);
        randomise(&mut model);
        let x = Tensor::<4>::random([2, channels, 48, 48], Distribution::Normal(0.0, 1.0), &device);
        assert_features_agree(model, x, &format!("{depth:?} dilated={dilated}"));
    }
}

#[test]
fn folded_material_models_match_eval_mode_and_are_not_saved() {
    let device = Device::flex();
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../configs/model");
    let base = MaterialModelConfig::load_toml(&root.join("cafn-tiny-64.toml")).unwrap();
    let s = base.input.crop_size;
    let rgb = Tensor::<4>::random([2, 3, s, s], Distribution::Normal(0.0, 1.0), &device);
    let depth =
        Tensor::<4>::random([2, base.input.depth_channels, s, s], Distribution::Normal(0.0, 1.0), &device);
    for arch in Architecture::ALL {
        let config = MaterialModelConfig { arch, ..base.clone() };
        let mut model = config.init(&device).unwrap();
        randomise(&mut model);
        let eval = model.forward(rgb.clone(), depth.clone());
        let fused: MaterialModel = model.fuse_for_inference();
        assert!(fused.is_fused());
        assert!(bn_keys(&fused).is_empty(), "{arch:?}: {:?}", bn_keys(&fused));
        let out = fused.forward(rgb.clone(), depth.clone());
        assert_close(&format!("{arch:?} logits"), values(out.logits), values(eval.logits));
        assert_eq!(out.aux_logits.len(), eval.aux_logits.len());
        for (i, (a, e)) in out.aux_logits.into_iter().zip(eval.aux_logits).enumerate() {
            assert_close(&format!("{arch:?} aux {i}"), values(a), values(e));
        }
        let dir = tempfile::tempdir().unwrap();
        let err = matmap_model::checkpoint::save(dir.path(), &fused, &config, serde_json::Value::Null);
        assert!(err.is_err(), "{arch:?}: a folded model must not be saved as a checkpoint");
    }
}
