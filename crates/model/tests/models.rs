//! CAFN and baselines: shapes at every level, gradients through both branches and every gate,
//! the `other` rule, config files, summaries and checkpoint folders.

use std::path::PathBuf;

use burn::module::Module;
use burn::tensor::{Device, Distribution, Tensor};
use matmap_model::ModelError;
use matmap_model::cafn::{Cascade, FusionOutput, GateInput};
use matmap_model::checkpoint;
use matmap_model::material::{Architecture, MaterialModel, MaterialModelConfig, OtherRule, decide};
use matmap_model::summary::summarize;

fn config_path(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../configs/model").join(name)
}

/// The tiny CPU config, shrunk further (1/8 width, 32×32) for speed.
fn tiny(arch: Architecture) -> MaterialModelConfig {
    let mut c = MaterialModelConfig::load_toml(&config_path("cafn-tiny-64.toml")).unwrap();
    c.arch = arch;
    c.backbone.width_multiplier = 0.125;
    c.input.crop_size = 32;
    c
}

fn inputs(c: &MaterialModelConfig, n: usize, device: &Device) -> (Tensor<4>, Tensor<4>) {
    let s = c.input.crop_size;
    (
        Tensor::random([n, 3, s, s], Distribution::Normal(0.0, 1.0), device),
        Tensor::random([n, c.input.depth_channels, s, s], Distribution::Normal(0.0, 1.0), device),
    )
}

#[test]
fn committed_configs_parse_and_validate() {
    let paper = MaterialModelConfig::load_toml(&config_path("cafn-resnet101-224.toml")).unwrap();
    assert_eq!(paper.arch, Architecture::Cafn);
    assert_eq!(paper.backbone.depth, matmap_model::resnet::ResNetDepth::ResNet101);
    assert!(paper.backbone.dilated);
    assert_eq!((paper.input.crop_size, paper.other.threshold, paper.classes.len()), (224, 0.5, 10));
    let tiny = MaterialModelConfig::load_toml(&config_path("cafn-tiny-64.toml")).unwrap();
    assert_eq!(tiny.input.crop_size, 64);
    assert_eq!(tiny.backbone.depth, matmap_model::resnet::ResNetDepth::ResNet18);
    assert_eq!(tiny.classes, paper.classes);
    // A broken file is an error naming it.
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.toml");
    // An overlay of the shipped tiny config that breaks one value of its base.
    let base = config_path("cafn-tiny-64.toml").canonicalize().unwrap();
    std::fs::write(&bad, format!("extends = {:?}\n[other]\nthreshold = 5.0\n", base.display().to_string()))
        .unwrap();
    let err = MaterialModelConfig::load_toml(&bad).unwrap_err().to_string();
    assert!(err.contains("bad.toml") && err.contains("threshold"), "{err}");
}

#[test]
fn every_architecture_gives_logits_and_cafn_levels_have_backbone_shapes() {
    let device = Device::flex();
    for arch in Architecture::ALL {
        let c = tiny(arch);
        let model = c.init(&device).unwrap();
        assert_eq!(model.architecture(), arch);
        let (rgb, depth) = inputs(&c, 2, &device);
        let out = model.forward(rgb.clone(), depth.clone());
        assert_eq!(out.logits.dims(), [2, 10], "{arch:?}");
        let expected_aux = match arch {
            Architecture::Cafn => 4,
            Architecture::LateFusionScores => 2,
            _ => 0,
        };
        assert_eq!(out.aux_logits.len(), expected_aux, "{arch:?}");
        for a in &out.aux_logits {
            assert_eq!(a.dims(), [2, 10]);
        }
        if let MaterialModel::Cafn(m) = &model {
            let cafn = m.forward(rgb, depth);
            let (ch, st) = (c.backbone.level_channels(), c.backbone.level_strides());
            for (i, level) in cafn.levels.iter().enumerate() {
                let side = 32 / st[i];
                assert_eq!(level.fused.dims(), [2, ch[i], side, side], "level {}", i + 1);
                assert_eq!(level.alpha.dims(), [2, 1, side, side], "level {}", i + 1);
            }
        }
    }
}

/// Late fusion of predictions: the softmax of its output is the mean of the two streams'
/// softmaxes, and the streams are its auxiliary logits.
#[test]
fn late_fusion_scores_average_the_streams_probabilities() {
    use burn::tensor::activation::softmax;
    let device = Device::flex();
    let c = tiny(Architecture::LateFusionScores);
    let model = c.init(&device).unwrap();
    let (rgb, depth) = inputs(&c, 3, &device);
    let out = model.forward(rgb, depth);
    let v = |t: burn::tensor::Tensor<2>| t.into_data().convert::<f32>().try_into_vec::<f32>().unwrap();
    let fused = v(softmax(out.logits.clone(), 1));
    let (pr, pd) = (v(softmax(out.aux_logits[0].clone(), 1)), v(softmax(out.aux_logits[1].clone(), 1)));
    for i in 0..fused.len() {
        assert!((fused[i] - 0.5 * (pr[i] + pd[i])).abs() < 1e-5, "{i}: {} vs {} {}", fused[i], pr[i], pd[i]);
    }
    // Log-probabilities: a finite log of each mean probability, even where one stream gives ~0.
    assert!(v(out.logits).iter().all(|x| x.is_finite() && *x <= 1e-6));
}

#[test]
fn interpretation_variants_all_run() {
    let device = Device::flex();
    for (gi, out, cascade) in [
        (GateInput::ImageMask, FusionOutput::Attention, Cascade::Independent),
        (GateInput::Features, FusionOutput::Attention, Cascade::Residual),
        (GateInput::ImageMask, FusionOutput::Complementary, Cascade::Residual),
    ] {
        let mut c = tiny(Architecture::Cafn);
        c.fusion.gate_input = gi;
        c.fusion.output = out;
        c.fusion.cascade = cascade;
        let model = c.init(&device).unwrap();
        let MaterialModel::Cafn(m) = &model else { unreachable!() };
        assert_eq!(m.residuals.len(), if cascade == Cascade::Residual { 4 } else { 0 });
        let (rgb, depth) = inputs(&c, 1, &device);
        let logits =
            model.forward(rgb, depth).logits.into_data().convert::<f32>().try_into_vec::<f32>().unwrap();
        assert!(logits.iter().all(|v| v.is_finite()), "{gi:?} {out:?} {cascade:?}");
    }
}

fn grad_norm<const D: usize>(p: &burn::module::Param<Tensor<D>>, grads: &burn::tensor::Gradients) -> f32 {
    p.val().grad(grads).map_or(0.0, |g| g.abs().sum().into_scalar::<f32>())
}

#[test]
fn gradients_reach_both_branches_and_every_gate() {
    let device = Device::flex().autodiff();
    let c = tiny(Architecture::Cafn);
    let model = c.init(&device).unwrap();
    let (rgb, depth) = inputs(&c, 2, &device);
    let out = model.forward(rgb, depth);
    let mut loss = out.logits.powi_scalar(2).mean();
    for a in out.aux_logits {
        loss = loss + a.powi_scalar(2).mean();
    }
    let grads = loss.backward();
    let MaterialModel::Cafn(m) = &model else { unreachable!() };
    assert!(grad_norm(&m.rgb.conv1.weight, &grads) > 0.0, "rgb stem");
    assert!(grad_norm(&m.depth.conv1.weight, &grads) > 0.0, "depth stem");
    for (i, g) in m.gates.iter().enumerate() {
        for (name, w) in
            [("W_RGB", &g.w_rgb.weight), ("W_Depth", &g.w_depth.weight), ("W_fuse", &g.w_fuse.weight)]
        {
            assert!(grad_norm(w, &grads) > 0.0, "gate {} {name} has no gradient", i + 1);
        }
    }
    for (i, r) in m.residuals.iter().enumerate() {
        assert!(grad_norm(&r.proj.weight, &grads) > 0.0, "cascade projection {}", i + 2);
    }
}

#[test]
fn other_rule_uses_the_configured_threshold() {
    let classes: Vec<String> = ["a", "b", "c"].map(String::from).to_vec();
    let rule = OtherRule { label: "other".into(), threshold: 0.5 };
    let p = decide(&[0.2, 0.7, 0.1], &classes, &rule);
    assert_eq!((p.index, p.label.as_str()), (1, "b"));
    let p = decide(&[0.4, 0.35, 0.25], &classes, &rule);
    assert_eq!((p.index, p.label.as_str()), (3, "other"));
    assert!((p.confidence - 0.4).abs() < 1e-6);
    let strict = OtherRule { threshold: 0.8, ..rule };
    assert_eq!(decide(&[0.2, 0.7, 0.1], &classes, &strict).label, "other");

    let device = Device::flex();
    let c = tiny(Architecture::RgbOnly);
    let model = c.init(&device).unwrap();
    let (rgb, depth) = inputs(&c, 3, &device);
    let preds = model.predict(rgb, depth, &c.classes, &c.other).unwrap();
    assert_eq!(preds.len(), 3);
    for p in preds {
        assert_eq!(p.probabilities.len(), 10);
        assert!((p.probabilities.iter().sum::<f32>() - 1.0).abs() < 1e-4);
        assert_eq!(p.index == 10, (p.confidence as f64) < 0.5);
    }
}

#[test]
fn summary_counts_add_up() {
    let device = Device::flex();
    let c = tiny(Architecture::Cafn);
    let s = summarize(&c, &device).unwrap();
    let model = c.init(&device).unwrap();
    assert_eq!(s.total_params, matmap_model::params::count_params(&model));
    assert!(model.num_params() > s.total_params, "burn also counts BatchNorm running statistics");
    assert_eq!(s.gate_params.len(), 5);
    assert_eq!(
        s.total_params,
        s.backbone_params
            + s.depth_backbone_params
            + s.gate_params.iter().sum::<usize>()
            + s.cascade_params
            + s.head_params
    );
    // Gate i: three C_i → 1 convolutions of 3×3 with bias.
    for (g, ch) in s.gate_params.iter().zip(c.backbone.level_channels()) {
        assert_eq!(*g, 3 * (ch * 9 + 1));
    }
    assert_eq!(
        s.layers.iter().find(|l| l.name == "rgb.layer4 (F5)").unwrap().output_shape,
        vec![1, 64, 4, 4]
    ); // 8·8 channels at 1/8 width, 32/8 pixels
    let late = summarize(&tiny(Architecture::LateFusion), &device).unwrap();
    assert_eq!(late.backbone_params, s.backbone_params);
    assert!(late.gate_params.is_empty());
    assert_eq!(late.total_params, late.backbone_params + late.depth_backbone_params + late.head_params);
}

#[test]
fn checkpoint_round_trip_and_mismatch_errors() {
    let device = Device::flex();
    let c = tiny(Architecture::Cafn);
    let model = c.init(&device).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let ck = dir.path().join("ck");
    checkpoint::save(&ck, &model, &c, serde_json::json!({"epochs": 3})).unwrap();
    assert!(ck.join("model.bpk").is_file() && ck.join("model.json").is_file());
    let leftovers: Vec<_> = std::fs::read_dir(&ck)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().contains(".tmp"))
        .collect();
    assert!(leftovers.is_empty());

    let (loaded, meta) = checkpoint::load_expecting(&ck, &c, &device).unwrap();
    assert_eq!(meta.training["epochs"], 3);
    assert_eq!(meta.classes, c.classes);
    assert_eq!(meta.architecture, "cafn");
    let (rgb, depth) = inputs(&c, 2, &device);
    let a = model
        .forward(rgb.clone(), depth.clone())
        .logits
        .into_data()
        .convert::<f32>()
        .try_into_vec::<f32>()
        .unwrap();
    let b = loaded.forward(rgb, depth).logits.into_data().convert::<f32>().try_into_vec::<f32>().unwrap();
    assert_eq!(a, b);

    // A different requested config is refused, naming the field.
    let mut other = c.clone();
    other.backbone.width_multiplier = 0.25;
    let err = checkpoint::load_expecting(&ck, &other, &device).unwrap_err();
    assert!(matches!(err, ModelError::CheckpointMismatch { .. }));
    assert!(err.to_string().contains("backbone"), "{err}");
    // model.json edited to another width no longer fits the weights.
    let json = std::fs::read_to_string(ck.join("model.json"))
        .unwrap()
        .replace("\"width_multiplier\": 0.125", "\"width_multiplier\": 0.25");
    std::fs::write(ck.join("model.json"), json).unwrap();
    let err = checkpoint::load(&ck, &device).unwrap_err().to_string();
    assert!(err.contains("model.bpk"), "{err}");
    // Garbage metadata and missing folders name the file.
    std::fs::write(ck.join("model.json"), "{").unwrap();
    assert!(checkpoint::load(&ck, &device).unwrap_err().to_string().contains("model.json"));
    assert!(checkpoint::load(&dir.path().join("nope"), &device).unwrap_err().to_string().contains("nope"));
}
