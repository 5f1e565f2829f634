//! The material-crop datasets: object views from `washington.rooms` rooms written in the
//! Washington RGB-D cropped layout and, from the same views, MINC-2500-layout patches. Every room
//! brings new instances, so instance-disjoint folds are possible. `washington.framing` chooses
//! turntable views (`views.rs`) or objects cut out of full room frames (`room_views.rs`).

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};

use rayon::prelude::*;
use serde::Serialize;

use crate::config::{Framing, SynthConfig};
use crate::materials::TextureLibrary;
use crate::room_views::{object_views, plan_room_views, render_room_view};
use crate::scene::Scene;
use crate::views::{ViewPlan, plan_views, shoot};
use crate::washington::{category, write_material_map, write_trials, write_view};
use crate::world::{crop_room, stream};
use crate::{minc, world};
use matmap_data::error::Result;
use matmap_data::taxonomy::Material;

/// Figures of the written crop datasets.
#[derive(Debug, Clone, Default, Serialize)]
pub struct CropStats {
    pub rooms: usize,
    /// Washington views written, categories and instances.
    pub views: usize,
    pub categories: usize,
    pub instances: usize,
    /// Views planned but dropped (too few visible object pixels); always 0 with `room` framing,
    /// whose views are the objects a frame shows.
    pub dropped_views: usize,
    /// MINC patches per material.
    pub minc: BTreeMap<String, usize>,
}

/// One written view: its category, instance, material and MINC patch path.
struct Written {
    cat: String,
    instance: usize,
    material: Material,
    patch: String,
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
    let (written, planned) = match cfg.washington.framing {
        Framing::Turntable => turntable_views(cfg, &rooms, seed, washington_dir, minc_dir, progress)?,
        Framing::Room => room_framed_views(cfg, &rooms, seed, washington_dir, minc_dir, progress)?,
    };
    let mut patches: BTreeMap<String, Vec<String>> = BTreeMap::new();
    let mut instances: BTreeMap<String, BTreeSet<usize>> = BTreeMap::new();
    let mut cat_material: BTreeMap<String, Material> = BTreeMap::new();
    for w in &written {
        patches.entry(w.material.name().to_string()).or_default().push(w.patch.clone());
        // Instances whose every view was dropped do not exist on disk; the lists name only these.
        instances.entry(w.cat.clone()).or_default().insert(w.instance);
        cat_material.insert(w.cat.clone(), w.material);
    }
    let ids: BTreeMap<String, Vec<usize>> =
        instances.iter().map(|(c, s)| (c.clone(), s.iter().copied().collect())).collect();
    write_trials(washington_dir, &ids, seed)?;
    write_material_map(washington_dir, &cat_material)?;
    minc::write_lists(minc_dir, &cfg.minc, &patches, seed)?;
    Ok(CropStats {
        rooms: rooms.len(),
        views: written.len(),
        categories: instances.len(),
        instances: instances.values().map(|s| s.len()).sum(),
        dropped_views: planned - written.len(),
        minc: patches.iter().map(|(c, p)| (c.clone(), p.len())).collect(),
    })
}

struct Task {
    room: usize,
    plan: ViewPlan,
    cat: String,
    instance: usize,
    material: Material,
    patch_no: usize,
}

/// Object-centred views (Washington's turntable videos); returns the written views and the
/// number planned.
fn turntable_views(
    cfg: &SynthConfig,
    rooms: &[Scene],
    seed: u64,
    washington_dir: &Path,
    minc_dir: &Path,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<(Vec<Written>, usize)> {
    // Plan every view up front (sequential, cheap) so names and numbers do not depend on threads.
    let mut instances: BTreeMap<String, usize> = BTreeMap::new();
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
    let results: Vec<Option<Written>> = tasks
        .par_iter()
        .enumerate()
        .map(|(k, t)| {
            let scene = &rooms[t.room];
            let view = shoot(cfg, scene, &t.plan, seed ^ (k as u64 + 1).wrapping_mul(0xA076_1D64_78BD_642F));
            progress(done.fetch_add(1, Ordering::Relaxed) + 1, total);
            let Some(view) = view else { return Ok(None) };
            write_view(washington_dir, &t.cat, t.instance, t.plan.video, t.plan.frame, &view)?;
            let img = minc::patch(&view, cfg.minc.patch);
            let patch =
                minc::write_patch(minc_dir, t.material.name(), t.patch_no, &img, cfg.minc.jpeg_quality)?;
            Ok(Some(Written { cat: t.cat.clone(), instance: t.instance, material: t.material, patch }))
        })
        .collect::<Result<_>>()?;
    Ok((results.into_iter().flatten().collect(), total))
}

/// Objects cut at their ground-truth boxes out of the YOLO set's full frames. Every object of a
/// room is an instance (numbered per category in scene order across rooms); each frame it is
/// visible in becomes one view of video 1, frame = the view's index in its room + 1.
fn room_framed_views(
    cfg: &SynthConfig,
    rooms: &[Scene],
    seed: u64,
    washington_dir: &Path,
    minc_dir: &Path,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<(Vec<Written>, usize)> {
    let mut numbering: BTreeMap<String, usize> = BTreeMap::new();
    let instance_of: Vec<Vec<(String, usize)>> = rooms
        .iter()
        .map(|scene| {
            scene
                .objects
                .iter()
                .map(|o| {
                    let cat = category(o.material, &o.class);
                    let n = numbering.entry(cat.clone()).or_insert(0);
                    *n += 1;
                    (cat, *n)
                })
                .collect()
        })
        .collect();
    let plans: Vec<_> =
        plan_room_views(cfg, rooms, seed).into_iter().step_by(cfg.washington.room_view_step).collect();
    let per_view = rooms.iter().map(|s| s.objects.len()).max().unwrap_or(0);
    let done = AtomicUsize::new(0);
    let written: Vec<Vec<Written>> = plans
        .par_iter()
        .enumerate()
        .map(|(k, plan)| {
            let scene = &rooms[plan.room];
            let (rendered, measured) = render_room_view(cfg, scene, plan, seed);
            let mut out = Vec::new();
            for (i, view) in object_views(cfg, &rendered, &measured) {
                let (cat, instance) = &instance_of[plan.room][i];
                let material = scene.objects[i].material;
                write_view(washington_dir, cat, *instance, 1, plan.index as u32 + 1, &view)?;
                let img = minc::patch(&view, cfg.minc.patch);
                // Unique per (view, object) without a shared counter, so threads cannot reorder it.
                let number = k * per_view + i + 1;
                let patch =
                    minc::write_patch(minc_dir, material.name(), number, &img, cfg.minc.jpeg_quality)?;
                out.push(Written { cat: cat.clone(), instance: *instance, material, patch });
            }
            progress(done.fetch_add(1, Ordering::Relaxed) + 1, plans.len());
            Ok(out)
        })
        .collect::<Result<_>>()?;
    let planned = written.iter().map(|w| w.len()).sum();
    Ok((written.into_iter().flatten().collect(), planned))
}
