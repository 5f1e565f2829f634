//! `matmap export`: a checkpoint's material classifier or detector as ONNX (logic in `matmap_train::export`).

use std::path::PathBuf;

use clap::Args;
use matmap_model::BackendKind;
use matmap_train::export::{check_with_onnxruntime, export_checkpoint};

#[derive(Args, Debug)]
pub struct ExportArgs {
    /// Checkpoint folder (model.bpk + model.json): a material classifier or a detector.
    #[arg(long)]
    pub checkpoint: PathBuf,
    /// ONNX file to write.
    #[arg(long)]
    pub onnx: PathBuf,
    /// Batch the export is traced with (and checked at); the graph's batch axis is dynamic.
    #[arg(long, default_value_t = 1)]
    pub batch: usize,
    /// Run the file with ONNX Runtime (library from ORT_DYLIB_PATH) and compare with Burn, at
    /// --batch and at --batch + 2 (the dynamic axis).
    #[arg(long)]
    pub check: bool,
    /// Print {export, check} as one JSON object.
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: ExportArgs, backend: BackendKind) -> anyhow::Result<()> {
    let device = backend.device()?;
    let export = export_checkpoint(&a.checkpoint, &a.onnx, a.batch, &device)?;
    let check = if a.check {
        let mut c = Vec::new();
        for batch in [a.batch, a.batch + 2] {
            c.push(check_with_onnxruntime(&a.checkpoint, &a.onnx, batch, &device)?);
        }
        Some(c)
    } else {
        None
    };
    if a.json {
        return super::print_json(&serde_json::json!({ "export": export, "check": check }));
    }
    let nodes: usize = export.graph.ops.values().sum();
    println!(
        "{}: {} ({} bytes, opset {}, batch {}, {} nodes)",
        a.onnx.display(),
        export.architecture,
        export.bytes,
        export.graph.opset.unwrap_or(0),
        export.batch,
        nodes
    );
    for v in export.graph.inputs.iter().chain(&export.graph.outputs) {
        println!("  {} {:?}", v.name, v.shape);
    }
    for c in check.iter().flatten() {
        println!(
            "onnxruntime check at batch {}: max abs diff {:.3e} (tolerance {:.0e}) OK",
            c.batch, c.max_abs_diff, c.tolerance
        );
    }
    Ok(())
}
