//! `matmap model summary` and the global `--backend` flag, end to end.

use std::process::Command;

fn matmap() -> Command {
    Command::new(env!("CARGO_BIN_EXE_matmap"))
}

#[test]
fn model_summary_json_reports_parameter_counts() {
    let root = env!("CARGO_MANIFEST_DIR");
    let out = matmap()
        .args(["--backend", "flex", "model", "summary", "--json", "--config"])
        .arg(format!("{root}/configs/model/cafn-tiny-64.toml"))
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).expect("one JSON document");
    let total = json["total_params"].as_u64().unwrap();
    let rgb = json["backbone_params"].as_u64().unwrap();
    let depth = json["depth_backbone_params"].as_u64().unwrap();
    let gates: u64 = json["gate_params"].as_array().unwrap().iter().map(|g| g.as_u64().unwrap()).sum();
    assert_eq!(json["gate_params"].as_array().unwrap().len(), 5);
    assert!(rgb > depth && depth > 0, "the depth stem has one input channel");
    assert_eq!(
        total,
        rgb + depth
            + gates
            + json["cascade_params"].as_u64().unwrap()
            + json["head_params"].as_u64().unwrap()
    );
}

#[test]
fn unknown_or_absent_backends_and_bad_configs_fail_clearly() {
    let out = matmap().args(["--backend", "tpu", "model", "summary", "--config", "x.toml"]).output().unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("unknown backend `tpu`"));
    let out = matmap().args(["model", "summary", "--config", "/nonexistent/model.toml"]).output().unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("/nonexistent/model.toml"));
}
