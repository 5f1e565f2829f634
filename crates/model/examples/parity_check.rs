//! Checks matmap's ResNets against the torchvision outputs written by
//! `scripts/parity_resnet.py` (which runs this): for every `DIR/<model>/manifest.json`, loads
//! `weights.safetensors` and `weights.pth`, runs the fixed input and requires relative error
//! < 1e-4 on the logits and on F¹…F⁵. Exits non-zero on any failure.
//!
//!     cargo run -p matmap-model --example parity_check -- .cache/parity

#[path = "../tests/common/parity.rs"]
mod parity;

use std::path::PathBuf;
use std::process::ExitCode;

use burn::tensor::Device;
use matmap_model::resnet::{ResNetConfig, ResNetDepth};

fn main() -> ExitCode {
    let Some(dir) = std::env::args().nth(1).map(PathBuf::from) else {
        eprintln!("usage: parity_check DIR (written by scripts/parity_resnet.py)");
        return ExitCode::FAILURE;
    };
    let device = Device::flex();
    let mut failures = 0;
    let mut entries: Vec<_> = std::fs::read_dir(&dir)
        .map(|r| r.filter_map(|e| e.ok().map(|e| e.path())).collect())
        .unwrap_or_else(|e| {
            eprintln!("{}: {e}", dir.display());
            Vec::new()
        });
    entries.sort();
    let mut checked = 0;
    for folder in entries.into_iter().filter(|p| p.join("manifest.json").is_file()) {
        let manifest: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(folder.join("manifest.json")).unwrap_or_default())
                .unwrap_or_default();
        let depth = match manifest["depth"].as_u64() {
            Some(18) => ResNetDepth::ResNet18,
            Some(34) => ResNetDepth::ResNet34,
            Some(50) => ResNetDepth::ResNet50,
            Some(101) => ResNetDepth::ResNet101,
            other => {
                eprintln!("{}: unsupported depth {other:?}", folder.display());
                failures += 1;
                continue;
            }
        };
        let dilated = manifest["dilated"].as_bool().unwrap_or(false);
        let size = manifest["size"].as_u64().unwrap_or(64) as usize;
        let outputs = parity::read_safetensors(&folder.join("outputs.safetensors"));
        for file in ["weights.safetensors", "weights.pth"] {
            let config = ResNetConfig::new(depth).with_dilated(dilated).with_fc(1000);
            let mut model = config.init(&device);
            if let Err(e) = model.load_torchvision(&folder.join(file)) {
                eprintln!("FAIL {}/{file}: {e}", folder.display());
                failures += 1;
                continue;
            }
            for (name, err) in parity::compare_outputs(&model, &outputs, size, &device) {
                let ok = err < 1e-4;
                println!(
                    "{} {}/{file} {name}: relative error {err:.3e}",
                    if ok { "ok  " } else { "FAIL" },
                    folder.display()
                );
                failures += usize::from(!ok);
                checked += 1;
            }
        }
    }
    if checked == 0 {
        eprintln!("{}: no model folders with manifest.json found", dir.display());
        return ExitCode::FAILURE;
    }
    if failures == 0 { ExitCode::SUCCESS } else { ExitCode::FAILURE }
}
