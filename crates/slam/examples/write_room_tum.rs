//! Writes the synthetic box room of the SLAM tests as a TUM RGB-D folder (rgb/, depth/ as 16-bit
//! PNG at scale 5000, rgb.txt, depth.txt, groundtruth.txt, camera.json), so `matmap slam` can be
//! run end to end on data with exact ground truth:
//!
//! `cargo run --release -p matmap-slam --example write_room_tum -- DIR [FRAMES] [WIDTH]`

#[path = "../tests/support/mod.rs"]
mod support;

use std::path::PathBuf;

use image::{ImageBuffer, Luma};
use matmap_data::frame::Camera;
use matmap_data::trajectory::{StampedPose, write_trajectory};
use matmap_data::tum_text::write_list;
use support::room::{Room, path_pose};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let dir = PathBuf::from(args.next().ok_or("usage: write_room_tum DIR [FRAMES] [WIDTH]")?);
    let n: usize = args.next().map(|a| a.parse()).transpose()?.unwrap_or(90);
    let width: u32 = args.next().map(|a| a.parse()).transpose()?.unwrap_or(640);
    let s = width as f64 / 640.0;
    let cam = Camera {
        fx: 520.0 * s,
        fy: 520.0 * s,
        cx: 320.0 * s - 0.5,
        cy: 240.0 * s - 0.5,
        width,
        height: width * 3 / 4,
        depth_scale: 5000.0,
    };
    std::fs::create_dir_all(dir.join("rgb"))?;
    std::fs::create_dir_all(dir.join("depth"))?;
    let room = Room::for_width(width);
    let (mut rgb_rows, mut depth_rows, mut gt) = (Vec::new(), Vec::new(), Vec::new());
    for i in 0..n {
        let ts = 1000.0 + i as f64 / 30.0;
        let pose = path_pose(i);
        let f = room.render(&cam, &pose, ts);
        let name = format!("{ts:.6}.png");
        f.rgb.save(dir.join("rgb").join(&name))?;
        let d16: ImageBuffer<Luma<u16>, Vec<u16>> = ImageBuffer::from_fn(cam.width, cam.height, |x, y| {
            let d = f.depth[(y * cam.width + x) as usize] as f64 * cam.depth_scale;
            Luma([d.round().clamp(0.0, 65535.0) as u16])
        });
        d16.save(dir.join("depth").join(&name))?;
        rgb_rows.push((ts, format!("rgb/{name}")));
        depth_rows.push((ts, format!("depth/{name}")));
        gt.push(StampedPose::new(ts, pose));
    }
    write_list(
        &dir.join("rgb.txt"),
        &["color images", "synthetic box room", "timestamp filename"],
        rgb_rows,
    )?;
    write_list(
        &dir.join("depth.txt"),
        &["depth maps", "synthetic box room", "timestamp filename"],
        depth_rows,
    )?;
    write_trajectory(&dir.join("groundtruth.txt"), &gt)?;
    std::fs::write(dir.join("camera.json"), serde_json::to_string_pretty(&cam)?)?;
    eprintln!("wrote {n} frames of {}×{} to {}", cam.width, cam.height, dir.display());
    Ok(())
}
