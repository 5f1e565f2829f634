//! `matmap model summary`.

use std::path::PathBuf;

use clap::{Args, Subcommand};
use matmap_model::BackendKind;
use matmap_model::material::MaterialModelConfig;
use matmap_model::summary::summarize;

#[derive(Subcommand, Debug)]
pub enum ModelCommand {
    /// Layers, output shapes and parameter counts (total, per branch, per fusion gate) of a
    /// model config.
    Summary(SummaryArgs),
}

#[derive(Args, Debug)]
pub struct SummaryArgs {
    /// Model config (TOML, e.g. configs/model/cafn-resnet101-224.toml).
    #[arg(long)]
    pub config: PathBuf,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

pub fn run(cmd: ModelCommand, backend: BackendKind) -> anyhow::Result<()> {
    match cmd {
        ModelCommand::Summary(a) => {
            let config = MaterialModelConfig::load_toml(&a.config)?;
            let summary = summarize(&config, &backend.device()?)?;
            if a.json {
                super::print_json(&summary)
            } else {
                print!("{}", summary.to_text());
                Ok(())
            }
        }
    }
}
