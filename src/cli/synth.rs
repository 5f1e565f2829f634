//! `matmap synth`: writes the synthetic RGB-D world (sequence, Washington crops, MINC patches,
//! YOLO detection set). Parsing and wiring only; the world lives in `matmap_data::synth`.

use std::io::IsTerminal;
use std::path::PathBuf;
use std::sync::Mutex;

use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use matmap_data::synth::contact::write_contact_sheet;
use matmap_data::synth::{SynthConfig, SynthOptions, synthesize};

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
    /// Also write a contact sheet PNG of the sequence (RGB | depth | labels).
    #[arg(long)]
    pub contact_sheet: Option<PathBuf>,
    /// Print the run's figures as one JSON object.
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: SynthArgs) -> anyhow::Result<()> {
    let cfg = match &a.config {
        Some(p) => SynthConfig::load(p)?,
        None => SynthConfig::default_config()?,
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
    let opts = SynthOptions {
        out: a.out.clone(),
        seed: a.seed.unwrap_or(cfg.seed),
        trajectory: a.trajectory.clone(),
        sequence: has("sequence"),
        crops: has("crops"),
        yolo: has("yolo"),
    };
    let terminal = std::io::stderr().is_terminal();
    let bar: Mutex<Option<(String, ProgressBar)>> = Mutex::new(None);
    let progress = |stage: &str, done: usize, total: usize| {
        let Ok(mut guard) = bar.lock() else { return };
        if terminal {
            if guard.as_ref().is_none_or(|(s, _)| s != stage) {
                if let Some((_, b)) = guard.take() {
                    b.finish();
                }
                let b = ProgressBar::new(total as u64);
                if let Ok(style) = ProgressStyle::with_template("{msg:>9} [{bar:40}] {pos}/{len} {elapsed}") {
                    b.set_style(style);
                }
                b.set_message(stage.to_string());
                *guard = Some((stage.to_string(), b));
            }
            if let Some((_, b)) = guard.as_ref() {
                b.set_position(done as u64);
            }
        } else if done == total || done.is_multiple_of(50) {
            eprintln!("synth: {stage} {done}/{total}");
        }
    };
    let summary = synthesize(&cfg, &opts, &progress)?;
    if let Ok(mut g) = bar.lock()
        && let Some((_, b)) = g.take()
    {
        b.finish();
    }
    if let Some(sheet) = &a.contact_sheet {
        write_contact_sheet(&a.out.join("sequence"), sheet, 4, 320)?;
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
