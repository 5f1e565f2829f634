//! The RGB-D sensor model (docs/synth.md): Kinect/RealSense-like axial noise
//! σ(z, θ) = a + b (z − z0)² + c/√z · θ²/(π/2 − θ)² (Nguyen, Izadi, Lovell 2012), disparity
//! quantisation (1/8 px, f·b = 580 px · 7.5 cm), range limits, dropouts on glass, dark and
//! specular surfaces and at grazing angles, flying pixels at depth edges, speckle holes, and a
//! colour sensor with shot and read noise and vignetting.

use image::RgbImage;
use nalgebra::Isometry3;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use crate::config::{SensorConfig, SynthConfig};
use crate::render::{Rendered, render_with_projector};
use crate::scene::Scene;
use crate::textures::linear_to_srgb;
use matmap_data::frame::Camera;

/// Axial depth noise σ (m) at depth `z` (m) and incidence angle `theta` (rad).
pub fn axial_sigma(cfg: &SensorConfig, z: f64, theta: f64) -> f64 {
    let th = theta.clamp(0.0, 1.4);
    let half_pi = std::f64::consts::FRAC_PI_2;
    cfg.sigma_a
        + cfg.sigma_b * (z - cfg.sigma_z0).powi(2)
        + cfg.sigma_angle / z.max(1e-3).sqrt() * th * th / ((half_pi - th) * (half_pi - th))
}

/// Depth after Kinect disparity quantisation (steps of `disparity_step` px of f·b/z).
pub fn quantise_disparity(cfg: &SensorConfig, z: f64) -> f64 {
    if cfg.focal_baseline <= 0.0 || cfg.disparity_step <= 0.0 || z <= 0.0 {
        return z;
    }
    let d = cfg.focal_baseline / z;
    let q = (d / cfg.disparity_step).round() * cfg.disparity_step;
    if q > 0.0 { cfg.focal_baseline / q } else { 0.0 }
}

/// A standard normal sample (Box–Muller).
pub fn gaussian(rng: &mut ChaCha8Rng) -> f64 {
    let u1 = rng.random::<f64>().max(1e-300);
    let u2 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// What the sensor measured for one window.
#[derive(Debug, Clone)]
pub struct Measured {
    pub rgb: RgbImage,
    /// Metres, 0.0 = no return.
    pub depth: Vec<f32>,
}

/// A full frame at the sequence camera (`cfg.camera`): rendered, then through the sensor with
/// `seed`. The sequence and the crop rooms' full-frame views are taken this way.
pub fn capture_frame(
    cfg: &SynthConfig,
    scene: &Scene,
    pose: &Isometry3<f64>,
    seed: u64,
) -> (Rendered, Measured) {
    let cam = cfg.camera;
    let rendered = render_with_projector(
        scene,
        &cfg.render,
        &cam,
        pose,
        [0, 0, cam.width, cam.height],
        cfg.sensor.projector_baseline_m,
    );
    let e = cfg.render.exposure;
    let measured = measure(&rendered, scene, &cfg.sensor, &cam, [e, e, e], seed);
    (rendered, measured)
}

/// Applies the sensor to a rendered window; `exposure` is the gain of each colour channel (equal
/// gains unless white balance is randomised). Every row draws from its own generator seeded by
/// (`seed`, row), so the result is the same whatever the thread count.
pub fn measure(
    r: &Rendered,
    scene: &Scene,
    cfg: &SensorConfig,
    cam: &Camera,
    exposure: [f64; 3],
    seed: u64,
) -> Measured {
    let (w, h) = (r.width(), r.height());
    let [x0, y0, _, _] = r.window;
    let (hw, hh) = (cam.width as f64 / 2.0, cam.height as f64 / 2.0);
    let diag2 = hw * hw + hh * hh;
    let rows: Vec<(Vec<[u8; 3]>, Vec<f32>)> = (0..h)
        .into_par_iter()
        .map(|j| {
            let mut rng =
                ChaCha8Rng::seed_from_u64(seed ^ ((y0 + j) as u64 + 1).wrapping_mul(0x9E37_79B9_7F4A_7C15));
            let mut rgb = Vec::with_capacity(w as usize);
            let mut dep = Vec::with_capacity(w as usize);
            for i in 0..w {
                let (x, y) = (x0 + i, y0 + j);
                let p = r.at(x, y);
                // Colour: vignetting, shot + read noise, sRGB.
                let rr = ((x as f64 - hw).powi(2) + (y as f64 - hh).powi(2)) / diag2;
                let vig = 1.0 - cfg.vignetting * rr;
                let mut c = [0u8; 3];
                for ((ck, rad), gain) in c.iter_mut().zip(p.radiance).zip(exposure) {
                    let lin = (rad as f64 * vig * gain).max(0.0);
                    let sd = (cfg.shot_noise * lin + cfg.read_noise * cfg.read_noise).sqrt();
                    *ck = linear_to_srgb((lin + sd * gaussian(&mut rng)) as f32);
                }
                rgb.push(c);
                dep.push(measure_depth(r, scene, cfg, x, y, &mut rng));
            }
            (rgb, dep)
        })
        .collect();
    let mut img = RgbImage::new(w, h);
    let mut depth = Vec::with_capacity((w * h) as usize);
    for (j, (rgb, dep)) in rows.into_iter().enumerate() {
        for (i, c) in rgb.into_iter().enumerate() {
            img.put_pixel(i as u32, j as u32, image::Rgb(c));
        }
        depth.extend(dep);
    }
    Measured { rgb: img, depth }
}

fn measure_depth(
    r: &Rendered,
    scene: &Scene,
    cfg: &SensorConfig,
    x: u32,
    y: u32,
    rng: &mut ChaCha8Rng,
) -> f32 {
    let p = r.at(x, y);
    let mut z = p.depth as f64;
    if z <= 0.0 {
        return 0.0;
    }
    let look = if p.object > 0 { Some(&scene.objects[p.object as usize - 1].look) } else { None };
    if p.projector_shadow {
        return 0.0;
    }
    // Transparent surfaces: the sensor drops out or sees what is behind.
    if let Some(l) = look
        && l.see_through > 0.0
    {
        let u = rng.random::<f32>();
        if u < l.dropout {
            return 0.0;
        }
        if u < l.dropout + l.see_through {
            z = p.behind as f64;
            if z <= 0.0 {
                return 0.0;
            }
        }
    } else if let Some(l) = look
        && rng.random::<f32>() < l.dropout
    {
        return 0.0;
    }
    // Flying pixels: mix with the farthest-differing 4-neighbour across a depth edge.
    let [x0, y0, x1, y1] = r.window;
    let mut edge = 0.0f64;
    for (dx, dy) in [(-1i64, 0i64), (1, 0), (0, -1), (0, 1)] {
        let (nx, ny) = (x as i64 + dx, y as i64 + dy);
        if nx < x0 as i64 || ny < y0 as i64 || nx >= x1 as i64 || ny >= y1 as i64 {
            continue;
        }
        let nz = r.at(nx as u32, ny as u32).depth as f64;
        if nz > 0.0 && (nz - z).abs() > edge.abs() {
            edge = nz - z;
        }
    }
    if edge.abs() > cfg.flying_edge_m && rng.random::<f64>() < cfg.flying_prob {
        z += edge * rng.random_range(0.2..0.8);
    }
    z += p.relief as f64;
    if let Some(l) = look
        && p.highlight > 0.5
        && rng.random::<f32>() < l.specular_dropout
    {
        return 0.0;
    }
    if (p.albedo_lum as f64) < cfg.dark_albedo && rng.random::<f64>() < cfg.dark_dropout * z / cfg.max_range_m
    {
        return 0.0;
    }
    if (p.cos as f64) < cfg.grazing_cos || rng.random::<f64>() < cfg.speckle_prob {
        return 0.0;
    }
    let theta = (p.cos as f64).clamp(0.0, 1.0).acos();
    z += axial_sigma(cfg, z, theta) * gaussian(rng);
    z = quantise_disparity(cfg, z);
    if z < cfg.min_range_m || z > cfg.max_range_m { 0.0 } else { z as f32 }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::SynthConfig;
    use matmap_data::taxonomy::Material;

    #[test]
    fn sigma_and_quantisation_follow_the_model() {
        let cfg = SynthConfig::default_config().unwrap().sensor;
        assert!((axial_sigma(&cfg, 0.4, 0.0) - 0.0012).abs() < 1e-12);
        assert!((axial_sigma(&cfg, 2.4, 0.0) - (0.0012 + 0.0019 * 4.0)).abs() < 1e-12);
        assert!(axial_sigma(&cfg, 1.0, 1.2) > axial_sigma(&cfg, 1.0, 0.2));
        // 1/8 px disparity steps: about z²/(8 f b) ≈ 2.9 mm at 1 m and 26 mm at 3 m.
        let step = |z: f64| cfg.focal_baseline / (cfg.focal_baseline / z - cfg.disparity_step) - z;
        assert!((step(1.0) - 0.0029).abs() < 3e-4 && (step(3.0) - 0.026).abs() < 3e-3);
        let q = quantise_disparity(&cfg, 1.2345);
        assert!((q - 1.2345).abs() < step(1.3) && quantise_disparity(&cfg, q) == q);
    }

    /// Two boxes of different materials side by side, 0.8 m in front of the camera; returns per
    /// box the fraction of pixels without depth and the std of measured − true depth.
    fn two_boxes(a: Material, b: Material) -> [(f64, f64); 2] {
        use crate::geometry::{Aabb, Shape, V3};
        use crate::materials::{TextureLibrary, object_appearance, surface_appearance};
        use crate::render::render;
        use crate::scene::SceneObject;
        use crate::world::{pose_looking_at, stream};
        let cfg = SynthConfig::default_config().unwrap();
        let mut cfg = cfg;
        cfg.textures.use_gimp = false;
        let lib = TextureLibrary::load(&cfg);
        let mut rng = stream(1, 1);
        let mut objects = Vec::new();
        for (k, m) in [a, b].into_iter().enumerate() {
            let shape = Shape::Box {
                c: V3::new(2.0, 1.75 + 0.5 * k as f64, 1.0),
                half: V3::new(0.02, 0.2, 0.2),
                yaw: 0.0,
            };
            let mut look = object_appearance(&cfg, &lib, m, &mut rng);
            look.albedo = crate::textures::Albedo::Procedural {
                kind: look.kind,
                colour: [0.5, 0.5, 0.5],
                tile_m: 0.2,
                offset: [0.0; 2],
                seed: 1,
            };
            objects.push(SceneObject {
                id: k as u16 + 1,
                class: "box".into(),
                material: m,
                parts: vec![shape],
                aabb: shape.aabb(),
                look,
            });
        }
        let scene = Scene {
            room: Aabb { min: V3::zeros(), max: V3::new(4.0, 4.0, 3.0) },
            objects,
            floor: surface_appearance(&cfg.room.floor, &lib, &mut rng),
            walls: surface_appearance(&cfg.room.walls, &lib, &mut rng),
            ceiling: surface_appearance(&cfg.room.ceiling, &lib, &mut rng),
            lights: vec![V3::new(1.0, 2.0, 2.9)],
        };
        let cam =
            Camera { fx: 300.0, fy: 300.0, cx: 79.5, cy: 59.5, width: 160, height: 120, depth_scale: 5000.0 };
        let pose = pose_looking_at(V3::new(1.18, 2.0, 1.0), V3::new(2.0, 2.0, 1.0));
        let r = render(&scene, &cfg.render, &cam, &pose, [0, 0, 160, 120]);
        let m = measure(&r, &scene, &cfg.sensor, &cam, [1.0; 3], 9);
        [1u16, 2].map(|id| {
            let (mut n, mut holes, mut res) = (0usize, 0usize, Vec::new());
            for (p, z) in r.pixels.iter().zip(&m.depth) {
                if p.instance != id {
                    continue;
                }
                n += 1;
                if *z == 0.0 { holes += 1 } else { res.push(*z as f64 - p.depth as f64) }
            }
            assert!(n > 500, "{n} pixels of box {id}");
            let mean = res.iter().sum::<f64>() / res.len().max(1) as f64;
            let sd = (res.iter().map(|r| (r - mean).powi(2)).sum::<f64>() / res.len().max(1) as f64).sqrt();
            (holes as f64 / n as f64, sd)
        })
    }

    /// Depth carries material evidence: glass drops out where plastic does not; sponge is
    /// rougher than metal.
    #[test]
    fn depth_statistics_differ_by_material() {
        let [glass, plastic] = two_boxes(Material::Glass, Material::Plastic);
        assert!(glass.0 > 0.2 && plastic.0 < 0.05, "holes: glass {} plastic {}", glass.0, plastic.0);
        let [sponge, metal] = two_boxes(Material::Sponge, Material::Metal);
        assert!(sponge.1 > 1.3 * metal.1, "roughness: sponge {} metal {}", sponge.1, metal.1);
    }

    #[test]
    fn gaussian_has_unit_variance() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let xs: Vec<f64> = (0..20000).map(|_| gaussian(&mut rng)).collect();
        let m = xs.iter().sum::<f64>() / xs.len() as f64;
        let v = xs.iter().map(|x| (x - m).powi(2)).sum::<f64>() / xs.len() as f64;
        assert!(m.abs() < 0.03 && (v - 1.0).abs() < 0.05, "{m} {v}");
    }
}
