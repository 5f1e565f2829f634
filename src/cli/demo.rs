//! `matmap demo`: the main job end to end on the synthetic world (`matmap_pipeline::demo`):
//! parse, run, print where `summary.md` is.

use std::path::PathBuf;

use clap::Args;
use matmap_data::config_file::Overrides;
use matmap_model::BackendKind;
use matmap_pipeline::demo::{DemoConfig, DemoOptions, run_demo};

use super::progress::Terminal;

#[derive(Args, Debug)]
pub struct DemoArgs {
    /// Output folder: world/, detector/, classifier/, cv/, export/, maps/, map/, summary.md.
    #[arg(long, default_value = "demo")]
    pub out: PathBuf,
    /// Demo config (TOML).
    #[arg(long, default_value = "configs/demo/default.toml")]
    pub config: PathBuf,
    /// Reuse the completed stages of an earlier run in --out (the default behaviour, stated).
    #[arg(long, conflicts_with = "force")]
    pub resume: bool,
    /// Redo every stage, removing the earlier outputs in --out.
    #[arg(long)]
    pub force: bool,
    /// Override a demo config value, `section.key=value` (TOML value; repeatable), after the
    /// file and its `extends` chain.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
}

pub fn run(a: DemoArgs, backend: BackendKind) -> anyhow::Result<()> {
    let config = DemoConfig::load_with(&a.config, &Overrides::parse(&a.set)?)?;
    let options = DemoOptions {
        out: a.out,
        config_path: a.config,
        force: a.force,
        backend,
        progress: Terminal::shared(),
    };
    let summary = run_demo(&config, &options)?;
    println!("{}", summary.display());
    Ok(())
}
