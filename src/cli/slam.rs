//! `matmap slam --sequence PATH --out trajectory.txt`: runs RGB-D SLAM over a sequence and writes
//! the camera trajectory in TUM format.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};

use anyhow::Context;
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use matmap_data::associate::associate;
use matmap_data::frame::{Camera, RgbdFrame, RgbdSource};
use matmap_data::image_io::{read_depth16, read_rgb};
use matmap_data::trajectory::write_trajectory;
use matmap_data::tum_text::read_list;
use matmap_data::{DataError, Result as DataResult};
use matmap_mapping::slam::dense::write_ply;
use matmap_mapping::slam::{Slam, SlamConfig, TrackingState};

#[derive(Args, Debug)]
pub struct SlamArgs {
    /// TUM RGB-D folder (rgb.txt, depth.txt, rgb/, depth/; camera.json if not the TUM default camera).
    #[arg(long)]
    pub sequence: PathBuf,
    /// Output trajectory (TUM format, camera-to-map poses of the tracked frames).
    #[arg(long)]
    pub out: PathBuf,
    /// SLAM settings (defaults: configs/slam.toml).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Camera intrinsics (camera.json); defaults to SEQUENCE/camera.json, else TUM's default
    /// 525/525/319.5/239.5 at 640×480 with depth scale 5000.
    #[arg(long)]
    pub camera: Option<PathBuf>,
    /// Also write the dense keyframe cloud (binary PLY, from the final keyframe poses).
    #[arg(long)]
    pub cloud: Option<PathBuf>,
    /// Print the summary as one JSON object on stdout.
    #[arg(long)]
    pub json: bool,
}

/// Minimal TUM folder reader (rgb.txt + depth.txt associated within 20 ms, as associate.py's
/// default). To be replaced by `matmap_data::tum::TumSequence` once that lands.
struct TumFolder {
    root: PathBuf,
    camera: Camera,
    pairs: Vec<(f64, String, f64, String)>,
    next: usize,
}

impl TumFolder {
    fn open(root: &Path, camera: Option<&Path>) -> DataResult<TumFolder> {
        let rgb = read_list(&root.join("rgb.txt"))?;
        let depth = read_list(&root.join("depth.txt"))?;
        let name = |e: &matmap_data::tum_text::ListEntry, file: &str| {
            e.fields.first().cloned().ok_or_else(|| {
                DataError::parse(root.join(file), format!("line {}: missing file name", e.line))
            })
        };
        let rt: Vec<f64> = rgb.iter().map(|e| e.timestamp).collect();
        let dt: Vec<f64> = depth.iter().map(|e| e.timestamp).collect();
        let mut pairs = Vec::new();
        for (i, j) in associate(&rt, &dt, 0.0, 0.02) {
            pairs.push((rt[i], name(&rgb[i], "rgb.txt")?, dt[j], name(&depth[j], "depth.txt")?));
        }
        let cam_path = camera.map(Path::to_path_buf).unwrap_or_else(|| root.join("camera.json"));
        let camera = if camera.is_some() || cam_path.exists() {
            Camera::load(&cam_path)?
        } else {
            Camera {
                fx: 525.0,
                fy: 525.0,
                cx: 319.5,
                cy: 239.5,
                width: 640,
                height: 480,
                depth_scale: 5000.0,
            }
        };
        Ok(TumFolder { root: root.to_path_buf(), camera, pairs, next: 0 })
    }

    fn load(&self, i: usize) -> DataResult<RgbdFrame> {
        let (ts, rgb_name, dts, depth_name) = &self.pairs[i];
        let rgb_path = self.root.join(rgb_name);
        let depth_path = self.root.join(depth_name);
        let rgb = read_rgb(&rgb_path)?;
        let d16 = read_depth16(&depth_path)?;
        if d16.dimensions() != rgb.dimensions() {
            return Err(DataError::format(
                &depth_path,
                format!(
                    "depth is {:?} but the RGB image {} is {:?}",
                    d16.dimensions(),
                    rgb_path.display(),
                    rgb.dimensions()
                ),
            ));
        }
        let scale = self.camera.depth_scale as f32;
        let depth = d16.as_raw().iter().map(|&d| d as f32 / scale).collect();
        Ok(RgbdFrame { timestamp: *ts, depth_timestamp: *dts, rgb, depth })
    }
}

impl RgbdSource for TumFolder {
    fn camera(&self) -> Camera {
        self.camera
    }
    fn len_hint(&self) -> Option<usize> {
        Some(self.pairs.len())
    }
    fn next_frame(&mut self) -> Option<DataResult<RgbdFrame>> {
        if self.next >= self.pairs.len() {
            return None;
        }
        self.next += 1;
        Some(self.load(self.next - 1))
    }
}

pub fn run(a: SlamArgs) -> anyhow::Result<()> {
    let config = match &a.config {
        Some(p) => SlamConfig::load(p)?,
        None => SlamConfig::default(),
    };
    let mut source = TumFolder::open(&a.sequence, a.camera.as_deref())
        .with_context(|| format!("cannot open sequence {}", a.sequence.display()))?;
    let n = source.len_hint().unwrap_or(0);
    let bar = if std::io::stderr().is_terminal() {
        let b = ProgressBar::new(n as u64);
        b.set_style(ProgressStyle::with_template("{bar:40} {pos}/{len} frames {msg} [{elapsed} < {eta}]")?);
        b
    } else {
        ProgressBar::hidden()
    };
    let mut slam = Slam::new(&config, source.camera());
    let log =
        |bar: &ProgressBar, msg: String| if bar.is_hidden() { eprintln!("{msg}") } else { bar.println(msg) };
    let mut lost_run = 0usize;
    let summary = slam.run(&mut source, |i, out| {
        bar.inc(1);
        let lost = out.state == TrackingState::Lost;
        if lost && lost_run == 0 {
            log(&bar, format!("frame {i}: tracking lost"));
        }
        if out.relocalised {
            log(&bar, format!("frame {i}: relocalised"));
        }
        lost_run = if lost { lost_run + 1 } else { 0 };
        if bar.is_hidden() && (i + 1) % 100 == 0 {
            eprintln!("{}/{n} frames", i + 1);
        }
    })?;
    bar.finish_and_clear();
    let trajectory = slam.trajectory();
    write_trajectory(&a.out, &trajectory)?;
    if let Some(path) = &a.cloud {
        let cloud = slam.dense_cloud();
        write_ply(path, &cloud)?;
        if !a.json {
            eprintln!("wrote {} dense points to {}", cloud.len(), path.display());
        }
    }
    if a.json {
        super::print_json(&summary)?;
    } else {
        eprintln!(
            "frames {} (tracked {}, lost {}), relocalisations {}, keyframes {} (created {}), map points {}, {:.1} ms/frame (ORB {:.1})",
            summary.frames,
            summary.tracked_frames,
            summary.lost_frames,
            summary.relocalisations,
            summary.keyframes,
            summary.keyframes_created,
            summary.map_points,
            summary.ms_per_frame,
            summary.ms_orb_per_frame
        );
        eprintln!("wrote {} poses to {}", trajectory.len(), a.out.display());
    }
    Ok(())
}
