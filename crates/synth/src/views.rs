//! Object-centred views for the crop datasets, as the Washington RGB-D turntable recorded them:
//! per object three "videos" at rising camera elevation (ids 1, 2, 4), a few frames around it,
//! with the Washington Kinect (focal 570.3 px, centre (320, 240) 1-based). Only the window the
//! object projects into is rendered.

use nalgebra::{Isometry3, Point3};
use rand::RngExt;
use rand_chacha::ChaCha8Rng;

use crate::config::SynthConfig;
use crate::geometry::V3;
use crate::noise::{Measured, measure};
use crate::render::{Rendered, Window, render_with_projector};
use crate::scene::Scene;
use crate::world::{camera_free, pose_looking_at};
use matmap_data::frame::Camera;

/// Washington video ids by elevation index (the real dataset has no video 3).
pub const VIDEO_IDS: [u32; 3] = [1, 2, 4];

/// The crop-view camera of the config; 0-based centre (w/2 − 1, h/2 − 1) equals depthToCloud.m's
/// 1-based (w/2, h/2).
pub fn view_camera(cfg: &SynthConfig) -> Camera {
    let w = &cfg.washington;
    Camera {
        fx: w.focal_px,
        fy: w.focal_px,
        cx: w.width as f64 / 2.0 - 1.0,
        cy: w.height as f64 / 2.0 - 1.0,
        width: w.width,
        height: w.height,
        depth_scale: 1000.0,
    }
}

/// One planned view of object `object` (index into the scene).
#[derive(Debug, Clone)]
pub struct ViewPlan {
    pub object: usize,
    pub video: u32,
    pub frame: u32,
    pub pose: Isometry3<f64>,
    pub window: Window,
}

/// Plans the views of one object; views whose camera would stand outside the room or inside an
/// object are tried from the opposite side, then dropped.
pub fn plan_views(cfg: &SynthConfig, scene: &Scene, object: usize, rng: &mut ChaCha8Rng) -> Vec<ViewPlan> {
    let cam = view_camera(cfg);
    let o = &scene.objects[object];
    let centre = o.aabb.centre();
    let radius = ((o.aabb.max - o.aabb.min).norm() / 2.0).max(0.02);
    let half_fov = ((cam.height as f64 / 2.0) / cam.fx).atan();
    let dist =
        (radius / (cfg.washington.object_fill * half_fov).tan()).max(cfg.sensor.min_range_m + radius + 0.05);
    let a0 = rng.random::<f64>() * std::f64::consts::TAU;
    let n = cfg.washington.frames_per_video.max(1);
    let mut plans = Vec::new();
    for (vi, elev) in cfg.washington.elevations_deg.iter().enumerate() {
        let e = elev.to_radians();
        for k in 0..n {
            let a = a0 + std::f64::consts::TAU * k as f64 / n as f64 + 0.3 * vi as f64;
            let chosen = [a, a + std::f64::consts::PI].into_iter().find_map(|az| {
                let pos = centre + V3::new(e.cos() * az.cos(), e.cos() * az.sin(), e.sin()) * dist;
                camera_free(scene, &pos, 0.05).then_some(pos)
            });
            let Some(pos) = chosen else { continue };
            let pose = pose_looking_at(pos, centre);
            let Some(window) = project_bounds(&cam, &pose, o.aabb.min, o.aabb.max, cfg.washington.margin_px)
            else {
                continue;
            };
            plans.push(ViewPlan { object, video: VIDEO_IDS[vi], frame: k as u32 + 1, pose, window });
        }
    }
    plans
}

/// Pixel window covering the projection of a box (plus margin), clipped to the image.
pub fn project_bounds(cam: &Camera, pose: &Isometry3<f64>, min: V3, max: V3, margin: u32) -> Option<Window> {
    let inv = pose.inverse();
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for k in 0..8 {
        let c = V3::new(
            if k & 1 == 0 { min.x } else { max.x },
            if k & 2 == 0 { min.y } else { max.y },
            if k & 4 == 0 { min.z } else { max.z },
        );
        let p = inv * Point3::from(c);
        let uv = cam.project([p.x, p.y, p.z])?;
        for j in 0..2 {
            lo[j] = lo[j].min(uv[j]);
            hi[j] = hi[j].max(uv[j]);
        }
    }
    let m = margin as f64;
    let x0 = (lo[0] - m).floor().max(0.0) as u32;
    let y0 = (lo[1] - m).floor().max(0.0) as u32;
    let x1 = ((hi[0] + m).ceil().max(0.0) as u32 + 1).min(cam.width);
    let y1 = ((hi[1] + m).ceil().max(0.0) as u32 + 1).min(cam.height);
    (x1 > x0 + 1 && y1 > y0 + 1).then_some([x0, y0, x1, y1])
}

/// A rendered and measured view with the object's mask and its crop box.
pub struct ObjectView {
    pub rendered: Rendered,
    pub measured: Measured,
    /// Mask of the object within the window.
    pub mask: Vec<bool>,
    pub pixels: usize,
    /// Crop `[x0, y0, x1, y1)` in full-image pixels (mask bounds + margin, inside the window).
    pub crop: Window,
    /// Mask centroid in full-image pixels.
    pub centroid: [f64; 2],
}

/// Renders a planned view; `None` when fewer than `washington.min_pixels` object pixels are visible.
pub fn shoot(cfg: &SynthConfig, scene: &Scene, plan: &ViewPlan, seed: u64) -> Option<ObjectView> {
    let cam = view_camera(cfg);
    let rendered = render_with_projector(
        scene,
        &cfg.render,
        &cam,
        &plan.pose,
        plan.window,
        cfg.sensor.projector_baseline_m,
    );
    let id = scene.objects[plan.object].id;
    let mask: Vec<bool> = rendered.pixels.iter().map(|p| p.instance == id).collect();
    let pixels = mask.iter().filter(|m| **m).count();
    if pixels < cfg.washington.min_pixels.max(1) {
        return None;
    }
    let w = rendered.width();
    let [wx0, wy0, wx1, wy1] = plan.window;
    let (mut lo, mut hi) = ([u32::MAX; 2], [0u32; 2]);
    let (mut sx, mut sy) = (0.0, 0.0);
    for (k, _) in mask.iter().enumerate().filter(|(_, m)| **m) {
        let (x, y) = (wx0 + k as u32 % w, wy0 + k as u32 / w);
        lo = [lo[0].min(x), lo[1].min(y)];
        hi = [hi[0].max(x), hi[1].max(y)];
        sx += x as f64;
        sy += y as f64;
    }
    let m = cfg.washington.margin_px;
    let crop = [
        lo[0].saturating_sub(m).max(wx0),
        lo[1].saturating_sub(m).max(wy0),
        (hi[0] + 1 + m).min(wx1),
        (hi[1] + 1 + m).min(wy1),
    ];
    let e = cfg.render.exposure;
    let measured = measure(&rendered, scene, &cfg.sensor, &cam, [e, e, e], seed);
    Some(ObjectView {
        rendered,
        measured,
        mask,
        pixels,
        crop,
        centroid: [sx / pixels as f64, sy / pixels as f64],
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::materials::TextureLibrary;
    use crate::world::{crop_room, stream};

    use crate::config::small_for_tests as small;

    /// A crop back-projected exactly as Washington's depthToCloud.m does (1-based pixels, centre
    /// (w/2, h/2), `loc` = 1-based top-left) lands on the object's surface.
    #[test]
    fn depth_to_cloud_of_a_crop_lands_on_the_object() {
        let cfg = small();
        let lib = TextureLibrary::load(&cfg);
        let scene = crop_room(&cfg, &lib, 4, 0);
        let cam = view_camera(&cfg);
        let mut rng = stream(4, 77);
        let mut checked = 0;
        for i in 0..scene.objects.len().min(6) {
            for plan in plan_views(&cfg, &scene, i, &mut rng).into_iter().take(2) {
                let Some(view) = shoot(&cfg, &scene, &plan, 1) else { continue };
                let loc = [view.crop[0] + 1, view.crop[1] + 1];
                for v in 1..=(view.crop[3] - view.crop[1]) {
                    for u in 1..=(view.crop[2] - view.crop[0]) {
                        let (x, y) = (u + loc[0] - 2, v + loc[1] - 2);
                        let px = view.rendered.at(x, y);
                        if px.instance != scene.objects[i].id || px.depth <= 0.0 {
                            continue;
                        }
                        let z = px.depth as f64;
                        let cx1 = cam.width as f64 / 2.0;
                        let cy1 = cam.height as f64 / 2.0;
                        let pc = Point3::new(
                            (u as f64 + loc[0] as f64 - 1.0 - cx1) * z / cam.fx,
                            (v as f64 + loc[1] as f64 - 1.0 - cy1) * z / cam.fy,
                            z,
                        );
                        let pw = plan.pose * pc;
                        let d = scene.objects[i].surface_distance(&V3::new(pw.x, pw.y, pw.z));
                        assert!(d < 1e-3, "object {i} view {}/{}: {d} m off", plan.video, plan.frame);
                        checked += 1;
                    }
                }
            }
        }
        assert!(checked > 200, "{checked}");
    }

    #[test]
    fn views_use_washington_videos_and_stay_in_the_room() {
        let cfg = small();
        let scene = crop_room(&cfg, &TextureLibrary::load(&cfg), 2, 1);
        let mut rng = stream(2, 5);
        let plans: Vec<ViewPlan> =
            (0..scene.objects.len()).flat_map(|i| plan_views(&cfg, &scene, i, &mut rng)).collect();
        assert!(!plans.is_empty());
        for p in &plans {
            assert!(VIDEO_IDS.contains(&p.video) && p.frame >= 1);
            assert!(scene.room.contains(&p.pose.translation.vector));
            assert!(p.window[2] <= cfg.washington.width && p.window[3] <= cfg.washington.height);
        }
        assert!(plans.iter().any(|p| p.video == 4), "video 4 (the third elevation) exists, 3 does not");
    }
}
