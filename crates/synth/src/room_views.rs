//! Full-frame views of the crop rooms: where the YOLO set's images come from and, with
//! `washington.framing = "room"`, the crop datasets too. A crop cut from such a frame at an
//! object's ground-truth box is what the mapper hands the classifier (a detector box in a
//! hand-held frame: the object at 1–3 m with floor, wall and neighbours around it), unlike the
//! object-centred turntable views of the Washington recordings (`views.rs`).

use nalgebra::Isometry3;
use rand::RngExt;

use crate::config::{RandomiseConfig, SynthConfig};
use crate::geometry::V3;
use crate::noise::{Measured, capture_frame};
use crate::render::Rendered;
use crate::scene::Scene;
use crate::sequence::instance_boxes;
use crate::views::ObjectView;
use crate::world::{camera_free, pose_looking_at, stream};

/// One planned full-frame view of crop room `room`.
#[derive(Debug, Clone)]
pub struct RoomView {
    pub room: usize,
    /// Index of the view within its room (0-based).
    pub index: usize,
    pub pose: Isometry3<f64>,
    /// In the YOLO set's validation split.
    pub val: bool,
}

/// Plans `yolo.views_per_room` views per room: free camera positions 1.2–3 m from a randomly
/// chosen object, at hand-held heights, looking at it. Draws from stream (seed, 7000 + room), so
/// the YOLO set and room-framed crops see the same frames.
pub fn plan_room_views(cfg: &SynthConfig, rooms: &[Scene], seed: u64) -> Vec<RoomView> {
    let mut views = Vec::new();
    for (r, scene) in rooms.iter().enumerate() {
        let mut rng = stream(seed, 7000 + r as u64);
        if scene.objects.is_empty() {
            continue;
        }
        for k in 0..cfg.yolo.views_per_room {
            for _try in 0..30 {
                let target = scene.objects[rng.random_range(0..scene.objects.len())].aabb.centre();
                let a = rng.random::<f64>() * std::f64::consts::TAU;
                let d = rng.random_range(1.2..3.0);
                let h = rng.random_range(cfg.trajectory.height_m[0] * 0.6..=cfg.trajectory.height_m[1]);
                let pos = V3::new(target.x + d * a.cos(), target.y + d * a.sin(), h);
                if camera_free(scene, &pos, 0.2) {
                    let val = rng.random::<f64>() < cfg.yolo.val_fraction;
                    views.push(RoomView { room: r, index: k, pose: pose_looking_at(pos, target), val });
                    break;
                }
            }
        }
    }
    views
}

/// Renders a room view at the sequence camera and applies the sensor; the noise seed depends on
/// (room, index) only, so the YOLO set and room-framed crops get the same frames.
pub fn render_room_view(
    cfg: &SynthConfig,
    scene: &Scene,
    view: &RoomView,
    seed: u64,
) -> (Rendered, Measured) {
    let seed = seed ^ ((view.room as u64) << 32 | view.index as u64);
    match &cfg.randomise {
        None => capture_frame(cfg, scene, &view.pose, seed),
        Some(rz) => {
            let (cfg, gains) = randomised(cfg, rz, seed);
            let cam = cfg.camera;
            let rendered = crate::render::render_with_projector(
                scene,
                &cfg.render,
                &cam,
                &view.pose,
                [0, 0, cam.width, cam.height],
                cfg.sensor.projector_baseline_m,
            );
            let measured = crate::noise::measure(&rendered, scene, &cfg.sensor, &cam, gains, seed);
            (rendered, measured)
        }
    }
}

/// The config of one randomised view and its per-channel exposure gains, drawn from a generator
/// of its own (keyed by the view's seed) so the sensor noise stream is unchanged.
fn randomised(cfg: &SynthConfig, rz: &RandomiseConfig, seed: u64) -> (SynthConfig, [f64; 3]) {
    use rand::SeedableRng;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ 0x5EED_DA7A_0000_0001);
    let mut draw = |[lo, hi]: [f64; 2]| if hi > lo { rng.random_range(lo..=hi) } else { lo };
    let mut c = cfg.clone();
    c.render.light_intensity *= draw(rz.light_intensity);
    c.render.ambient *= draw(rz.ambient);
    let exposure = c.render.exposure * draw(rz.exposure);
    let noise = draw(rz.noise);
    c.sensor.read_noise *= noise;
    c.sensor.shot_noise *= noise;
    let w = rz.white_balance;
    let gains = [0, 1, 2].map(|_| exposure * draw([1.0 - w, 1.0 + w]));
    (c, gains)
}

/// The objects of a rendered room view as crop views: per object with at least
/// `washington.min_pixels` visible pixels, its mask and the ground-truth box (what
/// `detections.jsonl` holds) widened by `washington.margin_px`. Returns (object index, view).
pub fn object_views(cfg: &SynthConfig, rendered: &Rendered, measured: &Measured) -> Vec<(usize, ObjectView)> {
    let [_, _, w, h] = rendered.window;
    let m = cfg.washington.margin_px;
    instance_boxes(rendered, cfg.washington.min_pixels.max(1))
        .into_iter()
        .map(|(id, b, pixels)| {
            let mask: Vec<bool> = rendered.pixels.iter().map(|p| p.instance == id).collect();
            let (mut sx, mut sy) = (0.0, 0.0);
            for (k, _) in mask.iter().enumerate().filter(|(_, m)| **m) {
                sx += (k as u32 % w) as f64;
                sy += (k as u32 / w) as f64;
            }
            let crop = [b[0].saturating_sub(m), b[1].saturating_sub(m), (b[2] + m).min(w), (b[3] + m).min(h)];
            let view = ObjectView {
                rendered: rendered.clone(),
                measured: measured.clone(),
                mask,
                pixels,
                crop,
                centroid: [sx / pixels as f64, sy / pixels as f64],
            };
            (id as usize - 1, view)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::small_for_tests as small;
    use crate::materials::TextureLibrary;
    use crate::world::crop_room;

    /// Every crop of a room view holds its object's whole visible mask and only pixels of the
    /// frame; the mask marks exactly that object's pixels.
    #[test]
    fn object_views_cover_their_masks() {
        let mut cfg = small();
        cfg.yolo.views_per_room = 3;
        let lib = TextureLibrary::load(&cfg);
        let rooms = vec![crop_room(&cfg, &lib, 3, 0)];
        let plans = plan_room_views(&cfg, &rooms, 3);
        assert_eq!(plans.len(), 3, "three free views in a generated room");
        let mut objects = 0;
        for p in &plans {
            assert!(rooms[0].room.contains(&p.pose.translation.vector));
            let (r, m) = render_room_view(&cfg, &rooms[0], p, 3);
            for (i, v) in object_views(&cfg, &r, &m) {
                let id = rooms[0].objects[i].id;
                let [x0, y0, x1, y1] = v.crop;
                assert!(x1 <= cfg.camera.width && y1 <= cfg.camera.height && x0 < x1 && y0 < y1);
                let w = cfg.camera.width;
                for (k, px) in r.pixels.iter().enumerate() {
                    let (x, y) = (k as u32 % w, k as u32 / w);
                    assert_eq!(v.mask[k], px.instance == id);
                    if v.mask[k] {
                        assert!(x >= x0 && x < x1 && y >= y0 && y < y1, "mask pixel outside the crop");
                    }
                }
                assert_eq!(v.mask.iter().filter(|b| **b).count(), v.pixels);
                assert!(v.pixels >= cfg.washington.min_pixels);
                objects += 1;
            }
        }
        assert!(objects > 0, "some object is visible in three views aimed at objects");
    }

    #[test]
    fn randomised_views_change_colour_not_geometry_and_repeat_per_seed() {
        let mut cfg = small();
        cfg.yolo.views_per_room = 2;
        let lib = TextureLibrary::load(&cfg);
        let rooms = vec![crop_room(&cfg, &lib, 3, 0)];
        let plans = plan_room_views(&cfg, &rooms, 3);
        let (r0, m0) = render_room_view(&cfg, &rooms[0], &plans[0], 3);
        cfg.randomise = Some(RandomiseConfig {
            light_intensity: [0.5, 1.5],
            ambient: [0.5, 1.5],
            exposure: [0.6, 1.4],
            white_balance: 0.2,
            noise: [1.0, 3.0],
        });
        let (r1, m1) = render_room_view(&cfg, &rooms[0], &plans[0], 3);
        let (_, m2) = render_room_view(&cfg, &rooms[0], &plans[0], 3);
        assert_eq!(m1.rgb, m2.rgb, "the same view draws the same randomisation");
        assert_ne!(m0.rgb, m1.rgb);
        // Geometry and labels are untouched: the same instances and depth.
        assert!(r0.pixels.iter().zip(&r1.pixels).all(|(a, b)| a.instance == b.instance));
        assert_eq!(m0.depth, m1.depth);
        let (_, other) = render_room_view(&cfg, &rooms[0], &plans[1], 3);
        assert_ne!(other.rgb, m1.rgb);
        let mut bad = cfg.randomise.clone().unwrap();
        bad.exposure = [1.2, 0.8];
        assert!(bad.validate().unwrap_err().contains("randomise.exposure"));
    }
}
