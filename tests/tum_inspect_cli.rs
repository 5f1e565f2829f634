//! End to end: `matmap data inspect` on the committed TUM fixture (the README's first command).

use std::process::Command;

#[test]
fn inspect_tum_mini_json() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures/tum_mini");
    let out =
        Command::new(env!("CARGO_BIN_EXE_matmap")).args(["data", "inspect", dir, "--json"]).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let j: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(j["format"], "tum");
    for (k, n) in [("rgb", 4), ("depth", 4), ("associated", 4), ("groundtruth", 14)] {
        assert_eq!(j[k], n, "{k}");
    }
    assert_eq!(j["camera"]["fx"], 52.5);
    assert_eq!(j["image_sizes"]["64x48"], 4);
    let d = &j["depth_stats"];
    assert!((d["min_m"].as_f64().unwrap() - 1.2).abs() < 1e-6 && d["max_m"].as_f64().unwrap() > 2.0, "{d}");
    assert!((d["invalid_fraction"].as_f64().unwrap() - 3.0 / 48.0).abs() < 1e-12, "{d}");
    // Text output too.
    let out = Command::new(env!("CARGO_BIN_EXE_matmap")).args(["data", "inspect", dir]).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success() && text.contains("associated pairs: 4"), "{text}");
}
