//! Writes a randomly initialised detector and material classifier checkpoint pair from the
//! shipped tiny configs (`configs/model/yolo-tiny.toml`, `configs/model/cafn-tiny-64.toml`,
//! `configs/crops-tiny.toml`), for timing `matmap detect` / `matmap map --detector --classifier`
//! where no trained weights are at hand (scripts/bench-detect.sh). Their boxes are meaningless.
//!
//! `tiny_checkpoints DIR [INPUT_SIZE] [CROP_SIZE] [MAX_DETECTIONS]` → `DIR/detector`, `DIR/classifier`

use std::path::{Path, PathBuf};

use burn::tensor::Device;
use matmap_perception::fixture::TinyCheckpoints;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let usage = "usage: tiny_checkpoints DIR [INPUT_SIZE] [CROP_SIZE] [MAX_DETECTIONS]";
    let dir = PathBuf::from(args.next().ok_or(usage)?);
    let mut sizes = TinyCheckpoints::default();
    if let Some(a) = args.next() {
        sizes.input_size = a.parse()?;
    }
    if let Some(a) = args.next() {
        sizes.crop_size = a.parse()?;
    }
    if let Some(a) = args.next() {
        sizes.max_detections = a.parse()?;
    }
    let configs = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs");
    let (det, cls) = sizes.write(&dir, &configs, &Device::flex())?;
    println!("{}\n{}", det.display(), cls.display());
    Ok(())
}
