//! Benchmark (not a test): ORB extraction and full tracking ms/frame at 640×480 on a rendered
//! sequence of the synthetic room. Run in release:
//!
//! `cargo build --workspace --examples && $CARGO_TARGET_DIR/debug/examples/bench_slam [FRAMES [REPEATS]]`
//! (matmap-slam is opt-level 3 in the dev profile). ORB extraction runs REPEATS (3) times over
//! the frames. Besides wall time it prints the CPU time of the whole process (every rayon
//! thread), which is what to compare on a box shared with other jobs; the SLAM run is split
//! into ORB, tracking proper and local mapping + loop closing (synchronous in this thread).

#[path = "../tests/support/mod.rs"]
mod support;

use std::time::Instant;

use matmap_data::frame::Camera;
use matmap_slam::orb::GrayImage;
use matmap_slam::{Slam, SlamConfig};
use support::room::{Room, SyntheticSequence};

/// CPU seconds (user + system) this thread has used, from /proc (Linux); the machine this runs
/// on is often shared, so wall time alone overstates the cost.
fn thread_cpu_s() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/thread-self/stat").ok()?;
    let after = stat.rsplit_once(')')?.1;
    let f: Vec<&str> = after.split_whitespace().collect();
    let ticks: f64 = f.get(11)?.parse::<f64>().ok()? + f.get(12)?.parse::<f64>().ok()?;
    Some(ticks / 100.0)
}

/// CPU seconds (user + system) of the whole process, all threads.
fn process_cpu_s() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    let after = stat.rsplit_once(')')?.1;
    let f: Vec<&str> = after.split_whitespace().collect();
    let ticks: f64 = f.get(11)?.parse::<f64>().ok()? + f.get(12)?.parse::<f64>().ok()?;
    Some(ticks / 100.0)
}

fn main() {
    let n: usize = std::env::args().nth(1).and_then(|a| a.parse().ok()).unwrap_or(60);
    let repeats: usize = std::env::args().nth(2).and_then(|a| a.parse().ok()).unwrap_or(3);
    let cam =
        Camera { fx: 520.0, fy: 520.0, cx: 319.5, cy: 239.5, width: 640, height: 480, depth_scale: 5000.0 };
    let t = Instant::now();
    let indices: Vec<usize> = (0..n).collect();
    let mut seq = SyntheticSequence::render(&Room::for_width(cam.width), cam, &indices);
    eprintln!("rendered {n} frames of 640×480 in {:.1} s", t.elapsed().as_secs_f64());
    let cfg = SlamConfig::default();

    let orb = cfg.orb.init();
    let grays: Vec<GrayImage> = seq.frames.iter().map(|f| GrayImage::from_rgb(&f.rgb, 19)).collect();
    let t = Instant::now();
    let c = process_cpu_s();
    let mut total = 0usize;
    for _ in 0..repeats {
        for g in &grays {
            total += orb.extract(g).0.len();
        }
    }
    let runs = (n * repeats) as f64;
    let orb_ms = t.elapsed().as_secs_f64() * 1e3 / runs;
    let orb_cpu = c.zip(process_cpu_s()).map(|(a, b)| (b - a) * 1e3 / runs).unwrap_or(f64::NAN);
    println!(
        "orb_extract_ms_per_frame wall {orb_ms:.2} process_cpu {orb_cpu:.2} (mean {:.0} keypoints, {} threads)",
        total as f64 / runs,
        rayon::current_num_threads()
    );

    let mut slam = Slam::new(&cfg, cam);
    let t = Instant::now();
    let c = thread_cpu_s();
    let pc = process_cpu_s();
    let mut times = Vec::new();
    let mut last = Instant::now();
    let summary = slam
        .run(&mut seq, |_, _, _| {
            times.push(last.elapsed().as_secs_f64() * 1e3);
            last = Instant::now();
        })
        .expect("synthetic frames fit the camera");
    let wall = t.elapsed().as_secs_f64() * 1e3 / n as f64;
    let cpu = c.zip(thread_cpu_s()).map(|(a, b)| (b - a) * 1e3 / n as f64).unwrap_or(f64::NAN);
    let pcpu = pc.zip(process_cpu_s()).map(|(a, b)| (b - a) * 1e3 / n as f64).unwrap_or(f64::NAN);
    times.sort_by(f64::total_cmp);
    println!(
        "slam_ms_per_frame wall {wall:.2} cpu {cpu:.2} (wall median {:.2}, p95 {:.2}); keyframes {} map points {} lost {}",
        times[times.len() / 2],
        times[times.len() * 95 / 100],
        summary.keyframes,
        summary.map_points,
        summary.lost_frames
    );
    let mapping = slam.tracker.mapping_ms / n as f64;
    println!(
        "slam_split_ms_per_frame orb {:.2} tracking {:.2} mapping {mapping:.2} (wall); process_cpu {pcpu:.2}",
        summary.ms_orb_per_frame,
        summary.ms_per_frame - summary.ms_orb_per_frame - mapping,
    );
}
