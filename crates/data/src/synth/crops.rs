//! The material-crop datasets: object views from `washington.rooms` rooms written in the
//! Washington RGB-D cropped layout and, from the same views, MINC-2500-layout patches. Every room
//! brings new instances, so instance-disjoint folds are possible.

use std::collections::BTreeMap;
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};

use rayon::prelude::*;
use serde::Serialize;

use crate::error::Result;
use crate::synth::config::SynthConfig;
use crate::synth::materials::TextureLibrary;
use crate::synth::views::{ViewPlan, plan_views, shoot};
use crate::synth::washington::{category, write_material_map, write_trials, write_view};
use crate::synth::world::{crop_room, stream};
use crate::synth::{minc, world};
use crate::taxonomy::Material;

/// Figures of the written crop datasets.
#[derive(Debug, Clone, Default, Serialize)]
pub struct CropStats {
    pub rooms: usize,
    /// Washington views written, categories and instances.
    pub views: usize,
    pub categories: usize,
    pub instances: usize,
    /// Views planned but dropped (too few visible object pixels).
    pub dropped_views: usize,
    /// MINC patches per material.
    pub minc: BTreeMap<String, usize>,
}

struct Task {
    room: usize,
    plan: ViewPlan,
    cat: String,
    instance: usize,
    material: Material,
    patch_no: usize,
}

/// Writes `washington_dir` (containing `rgbd-dataset/`) and `minc_dir`.
pub fn write_crop_datasets(
    cfg: &SynthConfig,
    lib: &TextureLibrary,
    seed: u64,
    washington_dir: &Path,
    minc_dir: &Path,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<CropStats> {
    let rooms: Vec<_> = (0..cfg.washington.rooms).map(|r| crop_room(cfg, lib, seed, r)).collect();
    // Plan every view up front (sequential, cheap) so names and numbers do not depend on threads.
    let mut instances: BTreeMap<String, usize> = BTreeMap::new();
    let mut cat_material: BTreeMap<String, Material> = BTreeMap::new();
    let mut patch_counter: BTreeMap<Material, usize> = BTreeMap::new();
    let mut tasks = Vec::new();
    for (r, scene) in rooms.iter().enumerate() {
        let mut rng = stream(seed, world::CROP_ROOM_BASE + 500 + r as u64);
        for (i, o) in scene.objects.iter().enumerate() {
            let plans = plan_views(cfg, scene, i, &mut rng);
            if plans.is_empty() {
                continue;
            }
            let cat = category(o.material, &o.class);
            let n = instances.entry(cat.clone()).or_insert(0);
            *n += 1;
            let instance = *n;
            cat_material.insert(cat.clone(), o.material);
            for plan in plans {
                let c = patch_counter.entry(o.material).or_insert(0);
                *c += 1;
                tasks.push(Task {
                    room: r,
                    plan,
                    cat: cat.clone(),
                    instance,
                    material: o.material,
                    patch_no: *c,
                });
            }
        }
    }
    let done = AtomicUsize::new(0);
    let total = tasks.len();
    let results: Vec<Option<(Material, String)>> = tasks
        .par_iter()
        .enumerate()
        .map(|(k, t)| {
            let scene = &rooms[t.room];
            let view = shoot(cfg, scene, &t.plan, seed ^ (k as u64 + 1).wrapping_mul(0xA076_1D64_78BD_642F));
            progress(done.fetch_add(1, Ordering::Relaxed) + 1, total);
            let Some(view) = view else { return Ok(None) };
            write_view(washington_dir, &t.cat, t.instance, t.plan.video, t.plan.frame, &view)?;
            let img = minc::patch(&view, cfg.minc.patch);
            let rel =
                minc::write_patch(minc_dir, t.material.name(), t.patch_no, &img, cfg.minc.jpeg_quality)?;
            Ok(Some((t.material, rel)))
        })
        .collect::<Result<_>>()?;
    let mut patches: BTreeMap<String, Vec<String>> = BTreeMap::new();
    for (m, rel) in results.iter().flatten() {
        patches.entry(m.name().to_string()).or_default().push(rel.clone());
    }
    // Instances whose every view was dropped do not exist on disk; keep the lists truthful.
    let mut written: BTreeMap<String, std::collections::BTreeSet<usize>> = BTreeMap::new();
    for (t, r) in tasks.iter().zip(&results) {
        if r.is_some() {
            written.entry(t.cat.clone()).or_default().insert(t.instance);
        }
    }
    let ids: BTreeMap<String, Vec<usize>> =
        written.iter().map(|(c, s)| (c.clone(), s.iter().copied().collect())).collect();
    cat_material.retain(|c, _| written.contains_key(c));
    write_trials(washington_dir, &ids, seed)?;
    write_material_map(washington_dir, &cat_material)?;
    minc::write_lists(minc_dir, &cfg.minc, &patches, seed)?;
    let views = results.iter().flatten().count();
    Ok(CropStats {
        rooms: rooms.len(),
        views,
        categories: written.len(),
        instances: written.values().map(|s| s.len()).sum(),
        dropped_views: total - views,
        minc: patches.iter().map(|(c, p)| (c.clone(), p.len())).collect(),
    })
}
