//! Benchmark (not a test): VOXM + propagation ms per keyframe of the semantic mapper on a
//! synthetic sequence with ground-truth poses and ground-truth detections, for the incremental
//! (dirty-region) update that `matmap map` runs and for a full recompute at every keyframe, in
//! wall time and in the CPU time of all the process's threads (`/proc/self/task/*/schedstat`: the
//! work runs on rayon's threads too; the machine is often shared, and wall time then overstates
//! the cost). It also checks, at every keyframe, that both
//! give the same per-voxel labels. `scripts/bench-mapper.sh` runs it.
//!
//! The `incremental` and `full` lines time `SemanticMap::update` alone (voxel matching, MSCC,
//! propagation); the `profile.json stages` line gives the stages as `matmap map` writes them, where
//! `voxm` also holds lifting the keyframe's boxes to 3D and `propagation` their association with the
//! map's objects (both done when the keyframe is added), and `cloud` adding its points.
//!
//! `cargo run -p matmap-mapping --example bench_mapper -- SEQUENCE [CONFIG.toml] [--incremental-only]`

use std::path::PathBuf;
use std::time::Instant;

use matmap_data::RgbdSource;
use matmap_data::detections::{DetectionSource, FileDetections, read_detections};
use matmap_data::tum::{TumOptions, TumSequence};
use matmap_mapping::pipeline::{GroundTruthPoses, KeyframePolicy, PoseSource};
use matmap_mapping::{MappingConfig, SemanticMap};

/// Nanoseconds all threads of this process have run on a CPU (Linux), the rayon workers
/// included: the sum of `/proc/self/task/*/schedstat`. The machine is often shared, and wall time
/// then overstates the cost.
fn process_cpu_ns() -> Option<u64> {
    let mut total = 0;
    for task in std::fs::read_dir("/proc/self/task").ok()? {
        let stat = std::fs::read_to_string(task.ok()?.path().join("schedstat")).ok()?;
        total += stat.split_whitespace().next()?.parse::<u64>().ok()?;
    }
    Some(total)
}

/// Wall and CPU milliseconds of `f`.
fn timed(f: impl FnOnce()) -> (f64, f64) {
    let (c0, t0) = (process_cpu_ns(), Instant::now());
    f();
    let wall = t0.elapsed().as_secs_f64() * 1e3;
    let cpu = match (c0, process_cpu_ns()) {
        (Some(a), Some(b)) => (b - a) as f64 / 1e6,
        _ => f64::NAN,
    };
    (wall, cpu)
}

fn summary(v: &[f64]) -> String {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let mean = s.iter().sum::<f64>() / s.len().max(1) as f64;
    let rank = ((0.95 * s.len() as f64).ceil() as usize).clamp(1, s.len().max(1));
    format!("mean {mean:7.1} p95 {:7.1}", s.get(rank - 1).copied().unwrap_or(f64::NAN))
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let (flags, mut args): (Vec<String>, Vec<String>) =
        std::env::args().skip(1).partition(|a| a.starts_with("--"));
    // `--incremental-only`: skip the full recompute (for profiling the incremental update alone).
    let incremental_only = flags.iter().any(|f| f == "--incremental-only");
    args.reverse();
    let usage = "usage: bench_mapper SEQUENCE [CONFIG.toml] [--incremental-only]";
    let seq_path = PathBuf::from(args.pop().ok_or(usage)?);
    let config = match args.pop() {
        Some(p) => MappingConfig::load(&PathBuf::from(p))?,
        None => MappingConfig::default(),
    };
    let seq = TumSequence::open(&seq_path, &TumOptions::default())?;
    let gt = seq.groundtruth().ok_or("the sequence has no groundtruth.txt")?.to_vec();
    let mut poses = GroundTruthPoses::new(gt, 0.02);
    let mut detector = FileDetections::new(
        read_detections(&seq_path.join("detections.jsonl"))?,
        config.keyframes.detection_time_tolerance,
    );
    let mut policy = KeyframePolicy::new(config.keyframes.clone());
    let mut incremental = SemanticMap::new(config.clone(), seq.camera());
    let mut full = SemanticMap::new(config, seq.camera());
    let (mut inc_wall, mut inc_cpu, mut full_wall, mut full_cpu) = (vec![], vec![], vec![], vec![]);
    let (mut voxm, mut propagation, mut cloud) = (vec![], vec![], vec![]);
    let mut identical = true;
    for i in 0..seq.len() {
        let frame = seq.read_frame(i)?;
        let Some(est) = poses.pose(&frame)? else { continue };
        if !policy.is_keyframe(&est.world_from_camera, i) {
            continue;
        }
        let det = detector.detect(&frame).map_err(|e| e.to_string())?;
        incremental.add_keyframe(&frame, est.world_from_camera, &det.detections);
        if !incremental_only {
            full.add_keyframe(&frame, est.world_from_camera, &det.detections);
        }
        let mut stages = Default::default();
        let (w, c) = timed(|| {
            stages = incremental.update();
        });
        inc_wall.push(w);
        inc_cpu.push(c);
        cloud.push(stages.cloud_ms);
        voxm.push(stages.voxm_ms);
        propagation.push(stages.propagation_ms);
        if incremental_only {
            continue;
        }
        let (w, c) = timed(|| {
            full.reset_labels();
            full.update();
        });
        full_wall.push(w);
        full_cpu.push(c);
        identical &= incremental.voxel_objects() == full.voxel_objects();
    }
    println!(
        "{}: {} keyframes, {} map points; VOXM + propagation ms per keyframe",
        seq_path.display(),
        inc_wall.len(),
        incremental.num_points()
    );
    println!("incremental  wall {}  cpu {}", summary(&inc_wall), summary(&inc_cpu));
    println!(
        "profile.json stages (wall): voxm (lifting + VOXM) {}  propagation (association + MSCC) {}  cloud {}",
        summary(&voxm),
        summary(&propagation),
        summary(&cloud)
    );
    if !incremental_only {
        println!("full         wall {}  cpu {}", summary(&full_wall), summary(&full_cpu));
        println!("identical per-voxel labels at every keyframe: {identical}");
    }
    Ok(())
}
