//! `matmap synth`: writes the synthetic RGB-D world (sequence, Washington crops, MINC patches,
//! YOLO detection set). Parsing and wiring only; the world lives in `matmap_synth`.

use std::path::PathBuf;

use clap::Args;
use matmap_data::config_file::Overrides;
use matmap_synth::contact::write_contact_sheet;
use matmap_synth::rosbag::BagCompression;
use matmap_synth::{SynthConfig, SynthOptions, synthesize};

use super::progress::Terminal;

#[derive(Args, Debug)]
pub struct SynthArgs {
    /// Output folder: receives sequence/, washington/, minc/ and yolo/.
    #[arg(long)]
    pub out: PathBuf,
    /// World config (TOML); default: the embedded configs/synth/default.toml.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Seed (default: the config's).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Replay this TUM groundtruth.txt as the camera path (lerp + slerp to the frame rate).
    #[arg(long)]
    pub trajectory: Option<PathBuf>,
    /// Parts to write, comma-separated: sequence, crops (Washington + MINC), yolo.
    #[arg(long, default_value = "sequence,crops,yolo", value_delimiter = ',')]
    pub parts: Vec<String>,
    /// Also write the sequence as DIR/sequence.bag (ROS1; rgb8, 32FC1 depth, CameraInfo) with
    /// this chunk compression: none, lz4 or bz2.
    #[arg(long)]
    pub bag: Option<String>,
    /// Also write a contact sheet PNG of the sequence: four frames, RGB | depth | labels, 256 px wide each.
    #[arg(long)]
    pub contact_sheet: Option<PathBuf>,
    /// Print the run's figures as one JSON object.
    /// Override a config value, `section.key=value` (TOML value; repeatable), after the file and
    /// its `extends` chain.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: SynthArgs) -> anyhow::Result<()> {
    let overrides = Overrides::parse(&a.set)?;
    let cfg = match &a.config {
        Some(p) => SynthConfig::load_with(p, &overrides)?,
        None => SynthConfig::default_with(&overrides)?,
    };
    for p in &a.parts {
        if !matches!(p.as_str(), "sequence" | "crops" | "yolo") {
            anyhow::bail!("--parts: unknown part `{p}` (expected sequence, crops, yolo)");
        }
    }
    let has = |p: &str| a.parts.iter().any(|x| x == p);
    if a.contact_sheet.is_some() && !has("sequence") {
        anyhow::bail!("--contact-sheet needs the sequence part");
    }
    let bag =
        a.bag.as_deref().map(BagCompression::parse).transpose().map_err(|e| anyhow::anyhow!("--bag: {e}"))?;
    if bag.is_some() && !has("sequence") {
        anyhow::bail!("--bag needs the sequence part");
    }
    let opts = SynthOptions {
        out: a.out.clone(),
        seed: a.seed.unwrap_or(cfg.seed),
        trajectory: a.trajectory.clone(),
        sequence: has("sequence"),
        crops: has("crops"),
        yolo: has("yolo"),
        bag,
    };
    let summary = synthesize(&cfg, &opts, &Terminal::new())?;
    if let Some(sheet) = &a.contact_sheet {
        write_contact_sheet(&a.out.join("sequence"), sheet, 4, 256)?;
    }
    let frames = summary.sequence.as_ref().map(|s| s.frames).unwrap_or(0);
    let ms_per_frame = if frames > 0 { summary.sequence_wall_s * 1000.0 / frames as f64 } else { 0.0 };
    if a.json {
        let mut v = serde_json::to_value(&summary)?;
        v["sequence_wall_s"] = serde_json::json!(summary.sequence_wall_s);
        v["ms_per_frame"] = serde_json::json!(ms_per_frame);
        super::print_json(&v)
    } else {
        if let Some(s) = &summary.sequence {
            println!(
                "sequence: {} frames, {} objects, {} boxes in {:.1} s ({ms_per_frame:.0} ms/frame) → {}",
                s.frames,
                s.objects,
                s.detections,
                summary.sequence_wall_s,
                a.out.join("sequence").display()
            );
        }
        if let Some(n) = summary.bag_frames {
            println!("bag: {n} frames → {}", a.out.join("sequence.bag").display());
        }
        if let Some(c) = &summary.crops {
            let patches: usize = c.minc.values().sum();
            println!(
                "crops: {} rooms, {} Washington views of {} instances in {} categories, {patches} MINC patches",
                c.rooms, c.views, c.instances, c.categories
            );
        }
        if let Some(y) = &summary.yolo {
            println!("yolo: {} train + {} val images, {} boxes", y.train_images, y.val_images, y.boxes);
        }
        println!(
            "textures: {} real tiles found, {} missing (procedural fallback)",
            summary.textures_found.len(),
            summary.textures_missing.len()
        );
        Ok(())
    }
}
