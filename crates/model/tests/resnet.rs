//! ResNet backbones: torchvision parity, parameter counts, weight import and its errors.

mod common;

use std::path::PathBuf;

use burn::tensor::Device;
use common::parity;
use matmap_model::ModelError;
use matmap_model::resnet::{ResNetConfig, ResNetDepth};

fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures").join(name)
}

#[test]
fn resnet18_matches_torchvision_logits_and_stage_features() {
    let device = Device::flex();
    let mut model = ResNetConfig::new(ResNetDepth::ResNet18).with_dilated(false).with_fc(1000).init(&device);
    let dir = tempfile::tempdir().unwrap();
    let weights = dir.path().join("resnet18.safetensors");
    parity::write_safetensors(&weights, &parity::generated_state(&model));
    let report = model.load_torchvision(&weights).unwrap();
    // 20 convs + 20 BNs x (weight, bias) + fc (weight, bias) = 62 parameters, + 20 BNs x 2 running stats.
    assert_eq!(report.applied, 62 + 40);
    let outputs = parity::read_safetensors(&fixture("resnet18_parity_64.safetensors"));
    let results = parity::compare_outputs(&model, &outputs, 64, &device);
    assert_eq!(results.len(), 6);
    for (name, err) in results {
        // Printed so `cargo test -- --nocapture` reports the parity figures, not only the bound.
        eprintln!("resnet18 parity {name}: relative error {err:.3e}");
        assert!(err < 1e-4, "{name}: relative error {err:e} against torchvision");
    }
}

#[test]
fn parameter_counts_match_torchvision_without_fc() {
    let device = Device::flex();
    for (depth, expected) in [
        (ResNetDepth::ResNet18, 11_176_512),
        (ResNetDepth::ResNet50, 23_508_032),
        (ResNetDepth::ResNet101, 42_500_160),
    ] {
        let model = ResNetConfig::new(depth).init(&device);
        assert_eq!(model.params(), expected, "{depth:?}");
        assert_eq!(model.backbone_params(), expected, "{depth:?}");
    }
    // With torchvision's fc (ResNet-18: 11,689,512).
    let with_fc = ResNetConfig::new(ResNetDepth::ResNet18).with_fc(1000).init(&device);
    assert_eq!(with_fc.params(), 11_689_512);
    assert_eq!(with_fc.backbone_params(), 11_176_512);
}

#[test]
fn stage_shapes_follow_the_dilated_layout() {
    let device = Device::flex();
    for depth in [ResNetDepth::ResNet18, ResNetDepth::ResNet50] {
        for dilated in [false, true] {
            let config = ResNetConfig::new(depth)
                .with_width_multiplier(0.125)
                .with_dilated(dilated)
                .with_in_channels(1);
            let model = config.init(&device);
            let x = burn::tensor::Tensor::<4>::zeros([2, 1, 64, 64], &device);
            let levels = model.features(x).levels;
            for (i, f) in levels.iter().enumerate() {
                let side = 64 / config.level_strides()[i];
                assert_eq!(
                    f.dims(),
                    [2, config.level_channels()[i], side, side],
                    "{depth:?} dilated={dilated} F{}",
                    i + 1
                );
            }
        }
    }
}

fn stem_values(model: &matmap_model::resnet::ResNet) -> Vec<f32> {
    model.conv1.weight.val().into_data().convert::<f32>().try_into_vec::<f32>().unwrap()
}

#[test]
fn pth_import_maps_torchvision_keys_and_averages_a_one_channel_stem() {
    let device = Device::flex();
    let path = fixture("resnet18_width16th.pth");
    let config =
        ResNetConfig::new(ResNetDepth::ResNet18).with_width_multiplier(1.0 / 16.0).with_dilated(false);
    // RGB stem, with fc: every parameter equals the generator's value for its torchvision key.
    let mut model = config.clone().with_fc(1000).init(&device);
    model.load_torchvision(&path).unwrap();
    let expected_stem = parity::draw("conv1.weight", &[4, 3, 7, 7]);
    assert_eq!(stem_values(&model), expected_stem);
    let ds = &model.layer2[0];
    let matmap_model::resnet::Block::Basic(block) = ds else { panic!("basic block expected") };
    let ds_bn = block
        .downsample
        .as_ref()
        .unwrap()
        .bn
        .as_ref()
        .unwrap()
        .running_var
        .value()
        .into_data()
        .convert::<f32>();
    assert_eq!(ds_bn.try_into_vec::<f32>().unwrap(), parity::draw("layer2.0.downsample.1.running_var", &[8]));
    // Linear weights are transposed to Burn's [in, out].
    let fc =
        model.fc.as_ref().unwrap().weight.val().into_data().convert::<f32>().try_into_vec::<f32>().unwrap();
    let torch_fc = parity::draw("fc.weight", &[1000, 32]);
    assert_eq!(fc[1], torch_fc[32]);

    // 1-channel stem, no fc: stem filters averaged over RGB, fc ignored and reported.
    let mut depth_model = config.with_in_channels(1).init(&device);
    let report = depth_model.load_torchvision(&path).unwrap();
    assert!(report.stem_averaged);
    assert_eq!(report.ignored, vec!["fc.bias".to_string(), "fc.weight".to_string()]);
    let averaged = stem_values(&depth_model);
    assert_eq!(averaged.len(), 4 * 49);
    for o in 0..4 {
        for j in 0..49 {
            let mean = (0..3).map(|c| expected_stem[(o * 3 + c) * 49 + j]).sum::<f32>() / 3.0;
            assert!((averaged[o * 49 + j] - mean).abs() < 1e-6);
        }
    }
}

#[test]
fn mismatched_weights_list_missing_unexpected_and_misshaped_keys() {
    let device = Device::flex();
    let path = fixture("resnet18_width16th.pth");
    // ResNet-34 has blocks layer1.2 etc. that ResNet-18 weights lack.
    let mut r34 = ResNetConfig::new(ResNetDepth::ResNet34).with_width_multiplier(1.0 / 16.0).init(&device);
    let err = r34.load_torchvision(&path).unwrap_err();
    let text = err.to_string();
    assert!(matches!(err, ModelError::Weights { .. }));
    assert!(text.contains("resnet18_width16th.pth"), "{text}");
    assert!(text.contains("missing: layer1.2.conv1.weight"), "{text}");
    // Wrong width: every conv is mis-shaped.
    let mut wide = ResNetConfig::new(ResNetDepth::ResNet18).with_width_multiplier(0.125).init(&device);
    let text = wide.load_torchvision(&path).unwrap_err().to_string();
    assert!(
        text.contains("mis-shaped: layer1.0.conv1.weight: model [8, 8, 3, 3], file [4, 4, 3, 3]"),
        "{text}"
    );
    // An extra key is unexpected.
    let dir = tempfile::tempdir().unwrap();
    let small = ResNetConfig::new(ResNetDepth::ResNet18).with_width_multiplier(1.0 / 16.0).init(&device);
    let mut state = parity::generated_state(&small);
    state.push(("layer5.0.conv1.weight".into(), vec![1], vec![0.0]));
    let file = dir.path().join("extra.safetensors");
    parity::write_safetensors(&file, &state);
    let mut model = ResNetConfig::new(ResNetDepth::ResNet18).with_width_multiplier(1.0 / 16.0).init(&device);
    let text = model.load_torchvision(&file).unwrap_err().to_string();
    assert!(text.contains("unexpected: layer5.0.conv1.weight"), "{text}");
    // Unknown format and missing file are errors naming the file.
    let text = model.load_torchvision(&dir.path().join("w.bin")).unwrap_err().to_string();
    assert!(text.contains("w.bin"), "{text}");
    std::fs::write(dir.path().join("bad.pth"), b"not a pickle").unwrap();
    let text = model.load_torchvision(&dir.path().join("bad.pth")).unwrap_err().to_string();
    assert!(text.contains("bad.pth"), "{text}");
}

#[test]
fn cafn_init_from_torchvision_gives_torchvision_features_in_the_rgb_branch() {
    let device = Device::flex();
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../configs/model/cafn-tiny-64.toml");
    let mut config = matmap_model::MaterialModelConfig::load_toml(&root).unwrap();
    config.backbone = ResNetConfig::new(ResNetDepth::ResNet18).with_dilated(false);
    assert_eq!(config.input.depth_channels, 1);
    // The torchvision ResNet-18 state that resnet18_parity_64.safetensors was computed from.
    let dir = tempfile::tempdir().unwrap();
    let weights = dir.path().join("resnet18.safetensors");
    let reference = ResNetConfig::new(ResNetDepth::ResNet18).with_dilated(false).with_fc(1000).init(&device);
    parity::write_safetensors(&weights, &parity::generated_state(&reference));

    let mut model = config.init(&device).unwrap();
    let report = model.init_from_torchvision(&weights).unwrap();
    assert_eq!(report.tensors_loaded(), 200);
    assert_eq!(report.ignored, ["fc.bias", "fc.weight"]);
    assert_eq!(report.reinitialised, ["gates", "residuals", "aux_heads", "head"]);
    let matmap_model::MaterialModel::Cafn(cafn) = &model else { panic!("a CAFN config") };
    let outputs = parity::read_safetensors(&fixture("resnet18_parity_64.safetensors"));
    let features = cafn.rgb.features(parity::generated_input(64, &device)).levels;
    for (i, f) in features.into_iter().enumerate() {
        let name = format!("f{}", i + 1);
        let (shape, expected) = &outputs[&name];
        assert_eq!(&f.dims().to_vec(), shape, "{name}");
        let err =
            parity::relative_error(&f.into_data().convert::<f32>().try_into_vec::<f32>().unwrap(), expected);
        eprintln!("cafn rgb branch {name}: relative error {err:.3e}");
        assert!(err < 1e-4, "{name}: relative error {err:e} against torchvision");
    }
    // The depth branch's 1-channel stem is the mean of the RGB filters.
    let stem = stem_values(&cafn.depth);
    let rgb_stem = parity::draw("conv1.weight", &[64, 3, 7, 7]);
    for (o, j) in [(0, 0), (17, 23), (63, 48)] {
        let mean = (0..3).map(|c| rgb_stem[(o * 3 + c) * 49 + j]).sum::<f32>() / 3.0;
        assert!((stem[o * 49 + j] - mean).abs() < 1e-6);
    }

    // 3-channel depth encodings (HHA, normals) take the RGB stem as it is.
    let mut c = config.clone();
    c.input.depth_channels = 3;
    let mut m = c.init(&device).unwrap();
    let r = m.init_from_torchvision(&weights).unwrap();
    assert!(r.notes.is_empty(), "{:?}", r.notes);
    let matmap_model::MaterialModel::Cafn(cafn) = &m else { panic!("a CAFN config") };
    assert_eq!(stem_values(&cafn.depth), rgb_stem);
}
