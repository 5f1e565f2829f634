//! The CPU ray caster: one primary ray per pixel (rayon across rows), Lambert + Blinn-Phong
//! shading from ceiling point lights with one shadow ray, glass transmission (one bounce through
//! the object), and the exact per-pixel ground truth the sensor model and the writers need.

use nalgebra::Isometry3;
use rayon::prelude::*;

use crate::config::RenderConfig;
use crate::geometry::{Hit, Ray, V3};
use crate::materials::Appearance;
use crate::scene::{Scene, Surface};
use crate::textures::{luminance, relief};
use matmap_data::frame::Camera;

/// A pixel window `[x0, y0, x1, y1)` of the full image.
pub type Window = [u32; 4];

/// Everything known about one rendered pixel.
#[derive(Debug, Clone, Copy, Default)]
pub struct PixelTruth {
    /// Linear radiance before exposure and sensor noise.
    pub radiance: [f32; 3],
    /// Noise-free depth along the optical axis (m) of the first surface; 0 when nothing was hit.
    pub depth: f32,
    /// Depth of the first surface behind a transparent one (0 when none).
    pub behind: f32,
    /// Cosine between the surface normal and the ray back to the camera.
    pub cos: f32,
    pub albedo_lum: f32,
    /// Mirror-like return towards the sensor, in [0, 1] (drives specular dropouts).
    pub highlight: f32,
    /// Surface relief (m) seen by the depth sensor.
    pub relief: f32,
    /// Material index (255 none) and object id (0 none).
    pub material: u8,
    pub instance: u16,
    /// Object index + 1 (0 for the room structure), for appearance lookups.
    pub object: u16,
    /// The surface lies in the IR projector's shadow (no depth on a structured-light sensor).
    pub projector_shadow: bool,
}

/// A rendered window.
#[derive(Debug, Clone)]
pub struct Rendered {
    pub window: Window,
    pub pixels: Vec<PixelTruth>,
}

impl Rendered {
    pub fn width(&self) -> u32 {
        self.window[2] - self.window[0]
    }
    pub fn height(&self) -> u32 {
        self.window[3] - self.window[1]
    }
    pub fn at(&self, x: u32, y: u32) -> &PixelTruth {
        &self.pixels[((y - self.window[1]) * self.width() + (x - self.window[0])) as usize]
    }
}

pub fn appearance(scene: &Scene, s: Surface) -> &Appearance {
    match s {
        Surface::Object(i) => &scene.objects[i].look,
        Surface::Floor => &scene.floor,
        Surface::Wall => &scene.walls,
        Surface::Ceiling => &scene.ceiling,
    }
}

/// Renders `window` of a camera with intrinsics `cam` at camera-to-room pose `pose`.
pub fn render(
    scene: &Scene,
    rc: &RenderConfig,
    cam: &Camera,
    pose: &Isometry3<f64>,
    window: Window,
) -> Rendered {
    render_with_projector(scene, rc, cam, pose, window, 0.0)
}

/// As [`render`], also testing each surface point against an IR projector `baseline` metres
/// along the camera's +x axis (0 = no projector test).
pub fn render_with_projector(
    scene: &Scene,
    rc: &RenderConfig,
    cam: &Camera,
    pose: &Isometry3<f64>,
    window: Window,
    baseline: f64,
) -> Rendered {
    let [x0, y0, x1, y1] = window;
    let projector =
        (baseline != 0.0).then(|| pose.translation.vector + pose.rotation * V3::new(baseline, 0.0, 0.0));
    let rows: Vec<Vec<PixelTruth>> = (y0..y1)
        .into_par_iter()
        .map(|v| {
            (x0..x1)
                .map(|u| {
                    let dc =
                        V3::new((u as f64 - cam.cx) / cam.fx, (v as f64 - cam.cy) / cam.fy, 1.0).normalize();
                    let ray = Ray { o: pose.translation.vector, d: pose.rotation * dc };
                    let mut px = pixel(scene, rc, &ray, dc.z);
                    if let Some(pr) = projector
                        && px.depth > 0.0
                    {
                        let p = ray.o + ray.d * (px.depth as f64 / dc.z);
                        let to = pr - p;
                        let dist = to.norm();
                        let d = to / dist;
                        // Start a little towards the projector so the surface does not shadow itself.
                        px.projector_shadow = scene.occluded(&Ray { o: p + d * 1e-4, d }, dist);
                    }
                    px
                })
                .collect()
        })
        .collect();
    Rendered { window, pixels: rows.into_iter().flatten().collect() }
}

fn pixel(scene: &Scene, rc: &RenderConfig, ray: &Ray, axial: f64) -> PixelTruth {
    let Some((hit, surf)) = scene.trace(ray, None) else {
        return PixelTruth { material: 255, ..Default::default() };
    };
    let look = appearance(scene, surf);
    let (mut radiance, albedo, highlight) = shade(scene, rc, ray, &hit, look);
    let mut px = PixelTruth {
        depth: (hit.t * axial) as f32,
        cos: (-hit.n.dot(&ray.d)).abs() as f32,
        albedo_lum: luminance(albedo),
        highlight,
        relief: relief(look.kind, hit.uv[0], hit.uv[1], look.relief_m, look.relief_period_m, look.seed)
            as f32,
        material: 255,
        ..Default::default()
    };
    if let Surface::Object(i) = surf {
        let o = &scene.objects[i];
        px.material = o.material.index();
        px.instance = o.id;
        px.object = i as u16 + 1;
        if look.transmission > 0.0 {
            // Glass: continue through the object; Schlick-like loss of transmission at grazing angles.
            let p = ray.o + ray.d * hit.t;
            let through = Ray { o: p, d: ray.d };
            let t_eff = look.transmission * (1.0 - (1.0 - px.cos).powi(5));
            if let Some((h2, s2)) = scene.trace(&through, Some(i)) {
                let (behind_rad, _, _) = shade(scene, rc, &through, &h2, appearance(scene, s2));
                for k in 0..3 {
                    radiance[k] =
                        (1.0 - t_eff) * radiance[k] + t_eff * behind_rad[k] * (0.6 + 0.4 * albedo[k]);
                }
                px.behind = ((hit.t + h2.t) * axial) as f32;
            }
        }
    }
    px.radiance = radiance;
    px
}

/// Local shading: ambient + Lambert + Blinn-Phong; returns radiance, albedo and the
/// mirror-like return towards the camera.
fn shade(
    scene: &Scene,
    rc: &RenderConfig,
    ray: &Ray,
    hit: &Hit,
    look: &Appearance,
) -> ([f32; 3], [f32; 3], f32) {
    let albedo = look.albedo.sample(hit.uv);
    let p = ray.o + ray.d * hit.t;
    let n = if hit.n.dot(&ray.d) > 0.0 { -hit.n } else { hit.n };
    let view = -ray.d;
    let amb = rc.ambient as f32;
    let mut out = [albedo[0] * amb, albedo[1] * amb, albedo[2] * amb];
    let spec_col = if look.metallic { albedo.map(|a| a.sqrt()) } else { [1.0; 3] };
    for (li, light) in scene.lights.iter().enumerate() {
        let to_l = light - p;
        let dist = to_l.norm();
        let l = to_l / dist;
        let ndl = n.dot(&l);
        if ndl <= 0.0 {
            continue;
        }
        if li == 0 && rc.shadows && scene.occluded(&Ray { o: p + n * 1e-6, d: l }, dist) {
            continue;
        }
        let atten = (rc.light_intensity / (1.0 + dist * dist)) as f32 / scene.lights.len() as f32;
        let h = (l + view).normalize();
        let spec = look.specular * (n.dot(&h).max(0.0) as f32).powf(look.shininess);
        for k in 0..3 {
            out[k] += atten * (albedo[k] * ndl as f32 * (1.0 - look.specular * 0.5) + spec * spec_col[k]);
        }
    }
    let highlight =
        if look.specular > 0.3 { (n.dot(&view).max(0.0) as f32).powf(look.shininess) } else { 0.0 };
    (out, albedo, highlight)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::SynthConfig;
    use crate::geometry::{Aabb, Shape};
    use crate::materials::{TextureLibrary, object_appearance, surface_appearance};
    use crate::scene::SceneObject;
    use crate::world::{pose_looking_at, stream};
    use matmap_data::taxonomy::Material;

    /// A post 0.5 m in front of a wall: the projector (to the camera's right) leaves a shadow
    /// band on the wall beside the post's left edge only.
    #[test]
    fn projector_shadow_falls_left_of_foreground_objects() {
        let mut cfg = SynthConfig::default_config().unwrap();
        cfg.textures.use_gimp = false;
        let lib = TextureLibrary::load(&cfg);
        let mut rng = stream(2, 2);
        let post = Shape::Box { c: V3::new(2.5, 2.0, 1.0), half: V3::new(0.05, 0.05, 1.0), yaw: 0.0 };
        let look = object_appearance(&cfg, &lib, Material::Wood, &mut rng);
        let scene = Scene {
            room: Aabb { min: V3::zeros(), max: V3::new(3.0, 4.0, 3.0) },
            objects: vec![SceneObject {
                id: 1,
                class: "post".into(),
                material: Material::Wood,
                parts: vec![post],
                aabb: post.aabb(),
                look,
            }],
            floor: surface_appearance(&cfg.room.floor, &lib, &mut rng),
            walls: surface_appearance(&cfg.room.walls, &lib, &mut rng),
            ceiling: surface_appearance(&cfg.room.ceiling, &lib, &mut rng),
            lights: vec![V3::new(1.5, 2.0, 2.9)],
        };
        let cam =
            Camera { fx: 200.0, fy: 200.0, cx: 79.5, cy: 59.5, width: 160, height: 120, depth_scale: 5000.0 };
        let pose = pose_looking_at(V3::new(1.0, 2.0, 1.0), V3::new(3.0, 2.0, 1.0));
        let r = render_with_projector(&scene, &cfg.render, &cam, &pose, [0, 0, 160, 120], 0.075);
        let row = 60;
        let cols: Vec<u32> = (0..160).filter(|&u| r.at(u, row).instance == 1).collect();
        let (first, last) = (cols[0], *cols.last().unwrap());
        let shadow = |range: std::ops::Range<u32>| range.filter(|&u| r.at(u, row).projector_shadow).count();
        assert!(shadow(first.saturating_sub(12)..first) >= 3, "no shadow left of the post");
        assert_eq!(shadow(last + 1..(last + 13).min(160)), 0, "shadow right of the post");
        assert_eq!(
            render(&scene, &cfg.render, &cam, &pose, [0, 0, 160, 120])
                .pixels
                .iter()
                .filter(|p| p.projector_shadow)
                .count(),
            0
        );
    }
}
