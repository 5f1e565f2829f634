//! `matmap predict`: the material of one crop from a checkpoint folder.

use std::path::PathBuf;

use clap::Args;
use matmap_model::BackendKind;

#[derive(Args, Debug)]
pub struct PredictArgs {
    /// Checkpoint folder (model.bpk + model.json, e.g. runs/cafn-tiny/best).
    #[arg(long)]
    pub checkpoint: PathBuf,
    /// RGB crop (PNG or JPEG).
    #[arg(long)]
    pub rgb: PathBuf,
    /// Depth crop (16-bit PNG in the training data's units, millimetres for Washington layout).
    #[arg(long)]
    pub depth: Option<PathBuf>,
    /// Print {material, probabilities, logits} as one JSON object.
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: PredictArgs, backend: BackendKind) -> anyhow::Result<()> {
    let r = matmap_train::evaluate::predict(&a.checkpoint, &a.rgb, a.depth.as_deref(), &backend.device()?)?;
    if a.json {
        return super::print_json(&r);
    }
    println!("{} ({:.1} %)", r.material, 100.0 * r.confidence);
    let mut probs: Vec<_> = r.probabilities.iter().collect();
    probs.sort_by(|a, b| b.1.total_cmp(a.1));
    for (name, p) in probs.iter().take(3) {
        println!("  {name:<10} {:.3}", p);
    }
    Ok(())
}
