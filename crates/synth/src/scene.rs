//! Room generation: floor, walls, ceiling, a desk where the camera looks, and 10–30 objects of the
//! paper's room classes (§IV) on the floor, on tables and on the walls, each with one taxonomy
//! material, placed without overlaps and away from the camera path.

use rand::RngExt;
use rand_chacha::ChaCha8Rng;

use crate::config::{ClassSpec, SynthConfig};
use crate::geometry::{Aabb, Hit, Ray, Shape, V3};
use crate::materials::{Appearance, TextureLibrary, object_appearance, surface_appearance};
use matmap_data::taxonomy::Material;

/// How a class's parts are built from its size.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ShapeKind {
    Box,
    Cylinder,
    Sphere,
    Chair,
    Table,
    Monitor,
    Bottle,
    Robot,
}

impl ShapeKind {
    pub fn parse(s: &str) -> std::result::Result<ShapeKind, String> {
        Ok(match s {
            "box" => ShapeKind::Box,
            "cylinder" => ShapeKind::Cylinder,
            "sphere" => ShapeKind::Sphere,
            "chair" => ShapeKind::Chair,
            "table" => ShapeKind::Table,
            "monitor" => ShapeKind::Monitor,
            "bottle" => ShapeKind::Bottle,
            "robot" => ShapeKind::Robot,
            other => return Err(format!("unknown shape `{other}`")),
        })
    }

    /// The parts of an object of size (w, d, h) standing at `base` (centre of its footprint, on
    /// its support) turned by `yaw`.
    pub fn build(self, size: V3, base: V3, yaw: f64) -> Vec<Shape> {
        let (w, d, h) = (size.x, size.y, size.z);
        let (s, c) = yaw.sin_cos();
        // A box given in the object frame (centre offset, half extents).
        let part = |off: V3, half: V3| Shape::Box {
            c: base + V3::new(c * off.x - s * off.y, s * off.x + c * off.y, off.z),
            half,
            yaw,
        };
        match self {
            ShapeKind::Box => vec![part(V3::new(0.0, 0.0, h / 2.0), size / 2.0)],
            ShapeKind::Cylinder => vec![Shape::Cylinder { base, r: w / 2.0, h }],
            ShapeKind::Sphere => vec![Shape::Sphere { c: base + V3::new(0.0, 0.0, w / 2.0), r: w / 2.0 }],
            ShapeKind::Chair => {
                let seat = (0.48 * h).min(0.48);
                let leg = 0.03;
                let mut v = vec![part(V3::new(0.0, 0.0, seat - 0.02), V3::new(w / 2.0, d / 2.0, 0.02))];
                for (sx, sy) in [(-1.0, -1.0), (1.0, -1.0), (-1.0, 1.0), (1.0, 1.0)] {
                    let off = V3::new(sx * (w / 2.0 - leg), sy * (d / 2.0 - leg), (seat - 0.04) / 2.0);
                    v.push(part(off, V3::new(leg / 2.0, leg / 2.0, (seat - 0.04) / 2.0)));
                }
                let back = h - seat;
                v.push(part(
                    V3::new(0.0, d / 2.0 - 0.015, seat + back / 2.0),
                    V3::new(w / 2.0, 0.015, back / 2.0),
                ));
                v
            }
            ShapeKind::Table => {
                let top = 0.03;
                let leg = 0.05;
                let mut v =
                    vec![part(V3::new(0.0, 0.0, h - top / 2.0), V3::new(w / 2.0, d / 2.0, top / 2.0))];
                for (sx, sy) in [(-1.0, -1.0), (1.0, -1.0), (-1.0, 1.0), (1.0, 1.0)] {
                    let off = V3::new(sx * (w / 2.0 - leg), sy * (d / 2.0 - leg), (h - top) / 2.0);
                    v.push(part(off, V3::new(leg / 2.0, leg / 2.0, (h - top) / 2.0)));
                }
                v
            }
            ShapeKind::Monitor => vec![
                part(V3::new(0.0, 0.0, 0.0075), V3::new(0.15 * w, d / 2.0, 0.0075)),
                part(V3::new(0.0, 0.0, 0.15 * h), V3::new(0.03, 0.02, 0.15 * h)),
                part(V3::new(0.0, 0.0, 0.3 * h + 0.35 * h), V3::new(w / 2.0, 0.02, 0.35 * h)),
            ],
            ShapeKind::Bottle => vec![
                Shape::Cylinder { base, r: w / 2.0, h: 0.7 * h },
                Shape::Cylinder { base: base + V3::new(0.0, 0.0, 0.7 * h), r: w / 5.0, h: 0.3 * h },
            ],
            ShapeKind::Robot => vec![
                Shape::Cylinder { base, r: w / 2.0, h: 0.6 * h },
                part(V3::new(0.0, 0.0, 0.8 * h), V3::new(w / 4.0, d / 4.0, 0.2 * h)),
            ],
        }
    }
}

/// One object of the world.
#[derive(Debug, Clone)]
pub struct SceneObject {
    /// Instance id (1-based; 0 in `instances/` means none).
    pub id: u16,
    pub class: String,
    pub material: Material,
    pub parts: Vec<Shape>,
    pub aabb: Aabb,
    pub look: Appearance,
}

impl SceneObject {
    /// Distance from `p` to the object's surface (the nearest part).
    pub fn surface_distance(&self, p: &V3) -> f64 {
        self.parts.iter().map(|s| s.signed_distance(p).abs()).fold(f64::INFINITY, f64::min)
    }
}

/// What a ray hit.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Surface {
    Object(usize),
    Floor,
    Wall,
    Ceiling,
}

/// A room with its objects and lights, in the room frame (z up, floor at z = 0).
#[derive(Debug, Clone)]
pub struct Scene {
    pub room: Aabb,
    pub objects: Vec<SceneObject>,
    pub floor: Appearance,
    pub walls: Appearance,
    pub ceiling: Appearance,
    pub lights: Vec<V3>,
}

/// Where the room is and what must stay free: the focus table's centre and the camera positions.
#[derive(Debug, Clone)]
pub struct RoomLayout {
    /// Room extent (x, y, height); the room spans [0, size].
    pub size: V3,
    /// Centre of the focus desk's footprint.
    pub focus_xy: [f64; 2],
    /// Points no object may come within `keep_out_m` of (camera positions).
    pub keep_out: Vec<V3>,
    pub keep_out_m: f64,
}

impl Scene {
    /// Nearest surface along the ray (objects, then the room's inside), skipping object `skip`.
    pub fn trace(&self, ray: &Ray, skip: Option<usize>) -> Option<(Hit, Surface)> {
        let inv = ray.d.map(|x| 1.0 / x);
        let (mut best, mut surf) = (self.room_hit(ray)?, None);
        for (i, o) in self.objects.iter().enumerate() {
            if Some(i) == skip || o.aabb.slab(ray, &inv, best.t).is_none() {
                continue;
            }
            for p in &o.parts {
                if let Some(h) = p.intersect(ray, best.t) {
                    best = h;
                    surf = Some(i);
                }
            }
        }
        let kind = match surf {
            Some(i) => Surface::Object(i),
            None if best.n.z > 0.5 => Surface::Floor,
            None if best.n.z < -0.5 => Surface::Ceiling,
            None => Surface::Wall,
        };
        Some((best, kind))
    }

    /// Whether an opaque object blocks the segment from the ray origin to `tmax` (shadow rays).
    pub fn occluded(&self, ray: &Ray, tmax: f64) -> bool {
        let inv = ray.d.map(|x| 1.0 / x);
        self.objects.iter().any(|o| {
            o.look.transmission < 0.5
                && o.aabb.slab(ray, &inv, tmax).is_some()
                && o.parts.iter().any(|p| p.intersect(ray, tmax).is_some())
        })
    }

    /// The room box seen from inside: the exit point of the ray.
    fn room_hit(&self, ray: &Ray) -> Option<Hit> {
        let (mut t, mut axis) = (f64::INFINITY, 0usize);
        for k in 0..3 {
            let tk = if ray.d[k] > 0.0 {
                (self.room.max[k] - ray.o[k]) / ray.d[k]
            } else if ray.d[k] < 0.0 {
                (self.room.min[k] - ray.o[k]) / ray.d[k]
            } else {
                f64::INFINITY
            };
            if tk < t {
                t = tk;
                axis = k;
            }
        }
        if !(t > 0.0 && t.is_finite()) {
            return None;
        }
        let p = ray.o + ray.d * t;
        let mut n = V3::zeros();
        n[axis] = -ray.d[axis].signum();
        let uv = match axis {
            0 => [p.y, p.z],
            1 => [p.x, p.z],
            _ => [p.x, p.y],
        };
        Some(Hit { t, n, uv })
    }
}

fn range(rng: &mut ChaCha8Rng, r: [f64; 2]) -> f64 {
    if r[1] > r[0] { rng.random_range(r[0]..r[1]) } else { r[0] }
}

fn pick_class<'a>(classes: &[&'a ClassSpec], rng: &mut ChaCha8Rng) -> &'a ClassSpec {
    let total: f64 = classes.iter().map(|c| c.weight).sum();
    let mut x = rng.random::<f64>() * total;
    for c in classes {
        if x < c.weight {
            return c;
        }
        x -= c.weight;
    }
    classes[classes.len() - 1]
}

/// Builds a room: structure, the focus desk at `layout.focus_xy`, further tables, then objects.
pub fn generate_scene(
    cfg: &SynthConfig,
    lib: &TextureLibrary,
    layout: &RoomLayout,
    rng: &mut ChaCha8Rng,
) -> Scene {
    let size = layout.size;
    let room = Aabb { min: V3::zeros(), max: size };
    let n_lights = cfg.render.lights.max(1);
    let lights = (0..n_lights)
        .map(|i| V3::new(size.x * (i as f64 + 1.0) / (n_lights as f64 + 1.0), size.y * 0.5, size.z - 0.05))
        .collect();
    let mut scene = Scene {
        room,
        objects: Vec::new(),
        floor: surface_appearance(&cfg.room.floor, lib, rng),
        walls: surface_appearance(&cfg.room.walls, lib, rng),
        ceiling: surface_appearance(&cfg.room.ceiling, lib, rng),
        lights,
    };
    let free_of_cameras = |b: &Aabb| !layout.keep_out.iter().any(|p| b.grow(layout.keep_out_m).contains(p));
    let add = |scene: &mut Scene,
               spec: &ClassSpec,
               kind: ShapeKind,
               size: V3,
               base: V3,
               yaw: f64,
               rng: &mut ChaCha8Rng| {
        let material = spec.materials[rng.random_range(0..spec.materials.len())];
        let parts = kind.build(size, base, yaw);
        let aabb = parts.iter().fold(Aabb::empty(), |a, p| a.union(&p.aabb()));
        let look = object_appearance(cfg, lib, material, rng);
        let id = scene.objects.len() as u16 + 1;
        scene.objects.push(SceneObject { id, class: spec.name.clone(), material, parts, aabb, look });
    };
    let sample_size = |spec: &ClassSpec, rng: &mut ChaCha8Rng| {
        let w = range(rng, spec.size[0]);
        // Round things keep a round footprint.
        let d = if matches!(spec.shape.as_str(), "cylinder" | "sphere" | "bottle") {
            w
        } else {
            range(rng, spec.size[1])
        };
        V3::new(w, d, range(rng, spec.size[2]))
    };
    let table_classes: Vec<&ClassSpec> = cfg.classes.iter().filter(|c| c.shape == "table").collect();
    let mut floor_fp: Vec<Aabb> = Vec::new();
    let mut tables: Vec<(Aabb, f64)> = Vec::new(); // top footprint, top height
    let n_tables = rng.random_range(cfg.room.tables[0]..=cfg.room.tables[1]);
    for k in 0..n_tables {
        let spec = table_classes[rng.random_range(0..table_classes.len())];
        for _try in 0..40 {
            let sz = sample_size(spec, rng);
            let yaw = if rng.random::<bool>() { 0.0 } else { std::f64::consts::FRAC_PI_2 };
            let half_diag = (sz.x.hypot(sz.y)) / 2.0 + 0.05;
            let (x, y) = if k == 0 {
                (layout.focus_xy[0], layout.focus_xy[1])
            } else {
                (range(rng, [half_diag, size.x - half_diag]), range(rng, [half_diag, size.y - half_diag]))
            };
            let parts = ShapeKind::Table.build(sz, V3::new(x, y, 0.0), yaw);
            let bb = parts.iter().fold(Aabb::empty(), |a, p| a.union(&p.aabb()));
            let inside =
                bb.min.x > 0.02 && bb.min.y > 0.02 && bb.max.x < size.x - 0.02 && bb.max.y < size.y - 0.02;
            // The focus desk may stand under the camera path (it is what the camera looks at).
            if !inside
                || floor_fp.iter().any(|f| f.grow(0.3).overlaps_xy(&bb))
                || (k > 0 && !free_of_cameras(&bb))
            {
                continue;
            }
            add(&mut scene, spec, ShapeKind::Table, sz, V3::new(x, y, 0.0), yaw, rng);
            floor_fp.push(bb);
            tables.push((bb, sz.z));
            break;
        }
    }
    let others: Vec<&ClassSpec> = cfg.classes.iter().filter(|c| c.shape != "table").collect();
    if others.is_empty() {
        return scene;
    }
    let n_objects = rng.random_range(cfg.room.objects[0]..=cfg.room.objects[1]);
    let mut table_fp: Vec<Aabb> = Vec::new();
    let mut wall_items: Vec<Aabb> = Vec::new();
    let mut placed = 0;
    let mut attempts = 0;
    while placed < n_objects && attempts < n_objects * 60 {
        attempts += 1;
        let spec = pick_class(&others, rng);
        let Ok(kind) = ShapeKind::parse(&spec.shape) else { continue };
        let sz = sample_size(spec, rng);
        let (base, yaw) = match spec.place.as_str() {
            "table" => {
                if tables.is_empty() {
                    continue;
                }
                let (top, hgt) = tables[rng.random_range(0..tables.len())];
                let m = sz.x.hypot(sz.y) / 2.0 + 0.01;
                if top.max.x - top.min.x < 2.0 * m || top.max.y - top.min.y < 2.0 * m {
                    continue;
                }
                let x = range(rng, [top.min.x + m, top.max.x - m]);
                let y = range(rng, [top.min.y + m, top.max.y - m]);
                (V3::new(x, y, hgt), rng.random::<f64>() * std::f64::consts::TAU)
            }
            "floor" => {
                let m = sz.x.hypot(sz.y) / 2.0 + 0.02;
                if size.x < 2.0 * m || size.y < 2.0 * m {
                    continue;
                }
                let x = range(rng, [m, size.x - m]);
                let y = range(rng, [m, size.y - m]);
                (V3::new(x, y, 0.0), rng.random::<f64>() * std::f64::consts::TAU)
            }
            _ => {
                // Against one of the four walls, its thin side (d) along the wall normal.
                let wall = rng.random_range(0..4);
                let along_len = if wall < 2 { size.x } else { size.y };
                let m = sz.x / 2.0 + 0.05;
                if along_len < 2.0 * m {
                    continue;
                }
                let a = range(rng, [m, along_len - m]);
                let off = sz.y / 2.0 + 0.002;
                let z = if spec.place == "door" {
                    0.0
                } else {
                    range(rng, [0.9, (size.z - sz.z - 0.2).max(0.95)])
                };
                let (x, y, yaw) = match wall {
                    0 => (a, off, 0.0),
                    1 => (a, size.y - off, 0.0),
                    2 => (off, a, std::f64::consts::FRAC_PI_2),
                    _ => (size.x - off, a, std::f64::consts::FRAC_PI_2),
                };
                (V3::new(x, y, z), yaw)
            }
        };
        let parts = kind.build(sz, base, yaw);
        let bb = parts.iter().fold(Aabb::empty(), |a, p| a.union(&p.aabb()));
        let inside = bb.min.x >= 0.0
            && bb.min.y >= 0.0
            && bb.max.x <= size.x
            && bb.max.y <= size.y
            && bb.max.z < size.z;
        if !inside || !free_of_cameras(&bb) {
            continue;
        }
        let overlap3 = |a: &Aabb, b: &Aabb| (0..3).all(|k| a.min[k] < b.max[k] && b.min[k] < a.max[k]);
        let ok = match spec.place.as_str() {
            "table" => !table_fp.iter().any(|f| f.grow(0.01).overlaps_xy(&bb)),
            "floor" => {
                !floor_fp.iter().any(|f| f.grow(0.05).overlaps_xy(&bb))
                    && !wall_items.iter().any(|f| overlap3(&f.grow(0.02), &bb))
            }
            "door" => {
                !wall_items.iter().any(|f| overlap3(&f.grow(0.05), &bb))
                    && !floor_fp.iter().any(|f| f.grow(0.05).overlaps_xy(&bb))
            }
            _ => {
                !wall_items.iter().any(|f| overlap3(&f.grow(0.05), &bb))
                    && !floor_fp.iter().any(|f| overlap3(&f.grow(0.02), &bb))
            }
        };
        if !ok {
            continue;
        }
        match spec.place.as_str() {
            "table" => table_fp.push(bb),
            "floor" => floor_fp.push(bb),
            "door" => {
                wall_items.push(bb);
                floor_fp.push(bb.grow(0.4));
            }
            _ => wall_items.push(bb),
        }
        add(&mut scene, spec, kind, sz, base, yaw, rng);
        placed += 1;
    }
    scene
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::{crop_room, sequence_world};

    use crate::config::small_for_tests as small;

    #[test]
    fn rooms_hold_the_configured_objects_without_overlaps_or_cameras_inside() {
        let cfg = small();
        let lib = TextureLibrary::load(&cfg);
        let mut materials_of: std::collections::BTreeMap<String, std::collections::BTreeSet<Material>> =
            Default::default();
        for seed in 0..4 {
            let w = sequence_world(&cfg, &lib, seed, None).unwrap();
            let s = &w.scene;
            let n_tables = s.objects.iter().filter(|o| o.class == "desk").count();
            let others = s.objects.len() - n_tables;
            assert!(
                n_tables >= 1 && (cfg.room.objects[0]..=cfg.room.objects[1]).contains(&others),
                "{others} objects"
            );
            for o in &s.objects {
                assert!(
                    s.room.grow(1e-9).contains(&o.aabb.min) && s.room.grow(1e-9).contains(&o.aabb.max),
                    "{} leaves the room",
                    o.class
                );
                materials_of.entry(o.class.clone()).or_default().insert(o.material);
            }
            for p in &w.poses {
                let c = p.world_from_camera.translation.vector;
                assert!(s.room.contains(&c));
                assert!(!s.objects.iter().any(|o| o.aabb.contains(&c)), "camera inside an object");
            }
            // Floor objects do not overlap each other (tables and table-top objects aside).
            let floor: Vec<&SceneObject> = s
                .objects
                .iter()
                .filter(|o| o.aabb.min.z < 1e-9 && o.class != "mat" && o.class != "door")
                .collect();
            for (a, oa) in floor.iter().enumerate() {
                for ob in &floor[a + 1..] {
                    assert!(!oa.aabb.overlaps_xy(&ob.aabb), "{} overlaps {}", oa.class, ob.class);
                }
            }
            let c = crop_room(&cfg, &lib, seed, 0);
            for o in &c.objects {
                materials_of.entry(o.class.clone()).or_default().insert(o.material);
            }
        }
        // The same class in different materials, different classes in the same material (paper §IV).
        assert!(materials_of.get("chair").is_some_and(|m| m.len() >= 2), "{materials_of:?}");
        let wood_classes = materials_of.values().filter(|m| m.contains(&Material::Wood)).count();
        assert!(wood_classes >= 2);
    }
}
