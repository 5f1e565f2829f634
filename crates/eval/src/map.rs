//! Map evaluation (docs/evaluation.md; the metrics of the paper's Tables III and IV).
//!
//! * The estimated map is moved into the ground-truth frame with the ATE alignment of its
//!   trajectory (passed in as `alignment`).
//! * Both clouds are voxelised at `voxel` (5 cm); a voxel's label is the majority material of its
//!   points. Only object points count on either side (ground-truth instance ≠ 0; estimated
//!   material ≠ unlabelled), because the mapper labels detected objects, not room surfaces.
//! * Per material m: IoU_m = |P_m ∩ G_m| / |P_m ∪ G_m| over voxels labelled m; mean IoU over the
//!   materials present in the ground truth; coverage = share of ground-truth object voxels that the
//!   estimate labels with any material.
//! * Objects: 3D AABB IoU between estimated objects (moved by `alignment`) and ground-truth objects;
//!   per group (material or object class), all-point interpolated average precision at IoU 0.25 and
//!   0.5, predictions ranked by confidence, each ground-truth object matched at most once (VOC
//!   protocol); mAP = mean AP over groups present in the ground truth.

use std::collections::{BTreeMap, HashMap};

use matmap_data::Material;
use nalgebra::{Isometry3, Point3};
use serde::Serialize;

use matmap_mapping::aabb::Aabb;
use matmap_mapping::lift::transform_point;
use matmap_mapping::voxel::{VoxelKey, key_of};

/// A labelled point (world frame) of either cloud.
#[derive(Debug, Clone, Copy)]
pub struct LabelledPoint {
    pub p: [f32; 3],
    pub material: u8,
}

/// An object of either side, for AP.
#[derive(Debug, Clone)]
pub struct EvalObject {
    pub class: String,
    pub material: Material,
    pub aabb: Aabb,
    /// Ranking score (predictions only).
    pub score: f32,
    /// The object's map points (predictions, when the map has them): its box in the ground-truth
    /// frame is then the box of its aligned points, not the box of its aligned box's corners,
    /// which a rotation between the frames (a SLAM map starts in the first camera's frame)
    /// inflates.
    pub points: Vec<[f32; 3]>,
}

#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct MaterialScore {
    pub material: Material,
    pub gt_voxels: usize,
    pub pred_voxels: usize,
    pub iou: f64,
    pub gt_objects: usize,
    pub ap25: Option<f64>,
    pub ap50: Option<f64>,
    /// Where the misses and false labels are (see [`VoxelErrors`]).
    pub errors: VoxelErrors,
    /// The IoU of the same map points labelled perfectly (see [`MapScores::ceiling_mean_iou`]).
    pub ceiling_iou: f64,
}

/// One material's voxel errors split by cause, so a user sees which stage loses the IoU.
#[derive(Debug, Clone, Copy, Default, Serialize, PartialEq)]
pub struct VoxelErrors {
    /// Ground-truth voxels of the material holding no map point (geometry: never mapped).
    pub missed_unmapped: usize,
    /// ... holding map points, none of them labelled (labels: the object was not assigned there).
    pub missed_unlabelled: usize,
    /// ... labelled with another material.
    pub missed_other_material: usize,
    /// Voxels labelled with the material that are room surface (no object) in the ground truth.
    pub false_on_background: usize,
    /// ... that are another material's object in the ground truth.
    pub false_on_other_object: usize,
    /// ... that hold no ground-truth surface at all (geometry: noise or misplaced surface).
    pub false_off_surface: usize,
}

#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct MapScores {
    pub voxel: f32,
    pub per_material: Vec<MaterialScore>,
    pub mean_iou: f64,
    pub coverage: f64,
    /// mAP over materials (Table IV) at 3D IoU 0.25 and 0.5.
    pub map25_material: f64,
    pub map50_material: f64,
    /// mAP over object classes (Table III) at 3D IoU 0.25 and 0.5.
    pub map25_class: f64,
    pub map50_class: f64,
    pub gt_objects: usize,
    pub detected_objects: usize,
    /// Of the ground-truth object voxels the map labels with a material, the share labelled with
    /// the right one.
    pub material_accuracy: f64,
    /// Voxels holding any map point (labelled or not).
    pub map_voxels: usize,
    /// Share of those that hold ground-truth surface (object or background): how much of the map's
    /// geometry is where the surfaces are.
    pub geometric_agreement: f64,
    /// The mean IoU of the same map points labelled perfectly: each point takes the ground-truth
    /// label of its voxel, or of the nearest surface voxel among its 26 neighbours, or none. The
    /// best any labelling of this geometry can score.
    pub ceiling_mean_iou: f64,
    /// Voxels by ground-truth and map label ([`VoxelConfusion`]).
    pub confusion: VoxelConfusion,
}

/// Voxel counts by ground-truth label and map label. Rows: the materials of ground-truth object
/// voxels, then [`BACKGROUND`] for map-labelled voxels that are no object in the ground truth.
/// Columns: the materials that occur on either side, then [`UNLABELLED`] (mapped, no label) and
/// [`UNMAPPED`] (no map point); `counts[row][column]`.
#[derive(Debug, Clone, Default, Serialize, PartialEq)]
pub struct VoxelConfusion {
    pub truth: Vec<String>,
    pub predicted: Vec<String>,
    pub counts: Vec<Vec<u64>>,
}

/// The row of [`VoxelConfusion`] for voxels that are no object in the ground truth.
pub const BACKGROUND: &str = "background";
/// The column for object voxels that hold map points, none of them labelled.
pub const UNLABELLED: &str = "unlabelled";
/// The column for object voxels that hold no map point.
pub const UNMAPPED: &str = "unmapped";

fn voxel_confusion(
    pred: &HashMap<VoxelKey, u8>,
    gt: &HashMap<VoxelKey, u8>,
    mapped: &HashMap<VoxelKey, Votes>,
) -> VoxelConfusion {
    let occurring = |labels: &mut dyn Iterator<Item = &u8>| {
        let present: Vec<u8> = labels.copied().collect();
        Material::WITH_OTHER.into_iter().filter(|m| present.contains(&m.index())).collect::<Vec<Material>>()
    };
    let rows = occurring(&mut gt.values());
    let columns = occurring(&mut gt.values().chain(pred.values()));
    let row_of = |l: u8| rows.iter().position(|m| m.index() == l);
    let col_of = |l: u8| columns.iter().position(|m| m.index() == l);
    let (nr, nc) = (rows.len(), columns.len());
    let mut counts = vec![vec![0u64; nc + 2]; nr + 1];
    for (k, &l) in gt {
        let Some(row) = row_of(l) else { continue };
        let col = match pred.get(k) {
            Some(&p) => col_of(p).expect("listed"),
            None if mapped.contains_key(k) => nc,
            None => nc + 1,
        };
        counts[row][col] += 1;
    }
    for (k, &p) in pred {
        if !gt.contains_key(k) {
            counts[nr][col_of(p).expect("listed")] += 1;
        }
    }
    let names = |ms: &[Material]| ms.iter().map(|m| m.name().to_string()).collect::<Vec<String>>();
    let mut truth = names(&rows);
    truth.push(BACKGROUND.into());
    let mut predicted = names(&columns);
    predicted.extend([UNLABELLED.into(), UNMAPPED.into()]);
    VoxelConfusion { truth, predicted, counts }
}

/// Label votes per voxel: the eleven labels, and slot [`SURFACE`] for points without one.
type Votes = [u32; 12];
const SURFACE: usize = 11;

fn voxel_votes(points: impl Iterator<Item = ([f32; 3], u8)>, voxel: f32) -> HashMap<VoxelKey, Votes> {
    let mut votes: HashMap<VoxelKey, Votes> = HashMap::new();
    for (p, m) in points {
        let slot = if (m as usize) <= 10 { m as usize } else { SURFACE };
        votes.entry(key_of(p, voxel)).or_insert([0; 12])[slot] += 1;
    }
    votes
}

/// A voxel's label: the majority of its labelled points (ties: the lower index); `None` when it
/// holds none.
fn majority(v: &Votes) -> Option<u8> {
    let best = (0..11).max_by_key(|&i| (v[i], std::cmp::Reverse(i)))?;
    (v[best] > 0).then_some(best as u8)
}

fn labels_of(votes: &HashMap<VoxelKey, Votes>) -> HashMap<VoxelKey, u8> {
    votes.iter().filter_map(|(k, v)| Some((*k, majority(v)?))).collect()
}

/// The perfect label of a map point at `p` (see [`MapScores::ceiling_mean_iou`]).
fn perfect_label(p: [f32; 3], voxel: f32, gt: &HashMap<VoxelKey, Votes>) -> u8 {
    let none = Material::Unlabeled.index();
    let key = key_of(p, voxel);
    if let Some(v) = gt.get(&key) {
        return majority(v).unwrap_or(none);
    }
    let mut best: Option<(f32, u8)> = None;
    for dz in -1..=1 {
        for dy in -1..=1 {
            for dx in -1..=1 {
                let k = [key[0] + dx, key[1] + dy, key[2] + dz];
                let Some(v) = gt.get(&k) else { continue };
                let c = matmap_mapping::voxel::centre_of(k, voxel);
                let d2: f32 = (0..3).map(|a| (c[a] - p[a]).powi(2)).sum();
                if best.is_none_or(|(bd, _)| d2 < bd) {
                    best = Some((d2, majority(v).unwrap_or(none)));
                }
            }
        }
    }
    best.map_or(none, |b| b.1)
}

/// Moves an AABB by a rigid transform (the box of its transformed corners).
pub fn transform_aabb(b: &Aabb, t: &Isometry3<f64>) -> Aabb {
    let mut min = [f32::INFINITY; 3];
    let mut max = [f32::NEG_INFINITY; 3];
    for i in 0..8 {
        let c = Point3::new(
            (if i & 1 == 0 { b.min[0] } else { b.max[0] }) as f64,
            (if i & 2 == 0 { b.min[1] } else { b.max[1] }) as f64,
            (if i & 4 == 0 { b.min[2] } else { b.max[2] }) as f64,
        );
        let q = t * c;
        for (k, v) in [q.x, q.y, q.z].into_iter().enumerate() {
            min[k] = min[k].min(v as f32);
            max[k] = max[k].max(v as f32);
        }
    }
    Aabb::new(min, max)
}

/// VOC all-point interpolated AP of `preds` against `gts` at `iou` (one group).
pub fn average_precision(preds: &[&EvalObject], gts: &[&EvalObject], iou: f32) -> Option<f64> {
    if gts.is_empty() {
        return None;
    }
    let mut order: Vec<&&EvalObject> = preds.iter().collect();
    order.sort_by(|a, b| b.score.total_cmp(&a.score));
    let mut taken = vec![false; gts.len()];
    let (mut tp, mut fp) = (0usize, 0usize);
    let mut curve: Vec<(f64, f64)> = Vec::new();
    for p in order {
        let best = gts
            .iter()
            .enumerate()
            .filter(|(i, _)| !taken[*i])
            .map(|(i, g)| (i, p.aabb.iou(&g.aabb)))
            .max_by(|a, b| a.1.total_cmp(&b.1));
        match best {
            Some((i, v)) if v >= iou => {
                taken[i] = true;
                tp += 1;
            }
            _ => fp += 1,
        }
        curve.push((tp as f64 / gts.len() as f64, tp as f64 / (tp + fp) as f64));
    }
    // Precision envelope, then area under the step curve.
    let mut ap = 0.0;
    let mut prev_recall = 0.0;
    for i in 0..curve.len() {
        let p_max = curve[i..].iter().map(|c| c.1).fold(0.0, f64::max);
        ap += (curve[i].0 - prev_recall) * p_max;
        prev_recall = curve[i].0;
    }
    Some(ap)
}

fn mean_ap<K: Ord + Clone>(
    preds: &[EvalObject],
    gts: &[EvalObject],
    key: impl Fn(&EvalObject) -> K,
    iou: f32,
) -> (f64, BTreeMap<K, f64>) {
    let mut groups: BTreeMap<K, (Vec<&EvalObject>, Vec<&EvalObject>)> = BTreeMap::new();
    for g in gts {
        groups.entry(key(g)).or_default().1.push(g);
    }
    for p in preds {
        if let Some(e) = groups.get_mut(&key(p)) {
            e.0.push(p);
        }
    }
    let per: BTreeMap<K, f64> = groups
        .iter()
        .filter_map(|(k, (p, g))| average_precision(p, g, iou).map(|ap| (k.clone(), ap)))
        .collect();
    let m = if per.is_empty() { 0.0 } else { per.values().sum::<f64>() / per.len() as f64 };
    (m, per)
}

/// Scores an estimated map against ground truth.
pub fn evaluate_map(
    estimated: &[LabelledPoint],
    estimated_objects: &[EvalObject],
    ground_truth: &[LabelledPoint],
    gt_objects: &[EvalObject],
    alignment: &Isometry3<f64>,
    voxel: f32,
) -> MapScores {
    let aligned: Vec<[f32; 3]> = estimated.iter().map(|lp| transform_point(&lp.p, alignment)).collect();
    let pred_votes = voxel_votes(aligned.iter().zip(estimated).map(|(p, lp)| (*p, lp.material)), voxel);
    let gt_votes = voxel_votes(ground_truth.iter().map(|lp| (lp.p, lp.material)), voxel);
    let pred = labels_of(&pred_votes);
    let gt = labels_of(&gt_votes);
    let perfect =
        labels_of(&voxel_votes(aligned.iter().map(|p| (*p, perfect_label(*p, voxel, &gt_votes))), voxel));
    let in_surface = pred_votes.keys().filter(|k| gt_votes.contains_key(*k)).count();
    let preds: Vec<EvalObject> = estimated_objects
        .iter()
        .map(|o| {
            let aabb = if o.points.is_empty() {
                transform_aabb(&o.aabb, alignment)
            } else {
                let aligned: Vec<[f32; 3]> = o.points.iter().map(|p| transform_point(p, alignment)).collect();
                Aabb::from_percentiles(&aligned, 0.0, 1.0).unwrap_or(o.aabb)
            };
            EvalObject { aabb, ..o.clone() }
        })
        .collect();
    let (map25_material, ap25) = mean_ap(&preds, gt_objects, |o| o.material, 0.25);
    let (map50_material, ap50) = mean_ap(&preds, gt_objects, |o| o.material, 0.5);
    let (map25_class, _) = mean_ap(&preds, gt_objects, |o| o.class.clone(), 0.25);
    let (map50_class, _) = mean_ap(&preds, gt_objects, |o| o.class.clone(), 0.5);
    let occupancy = Occupancy { map: &pred_votes, surface: &gt_votes };
    let (mut per_material, mean_iou) = material_ious(&pred, &gt, gt_objects, &ap25, &ap50, &occupancy);
    let (ceiling, ceiling_mean_iou) = material_ious(&perfect, &gt, gt_objects, &ap25, &ap50, &occupancy);
    for score in &mut per_material {
        score.ceiling_iou = ceiling.iter().find(|c| c.material == score.material).map_or(0.0, |c| c.iou);
    }
    let covered = gt.keys().filter(|k| pred.contains_key(*k)).count();
    let right = gt.iter().filter(|(k, l)| pred.get(*k) == Some(l)).count();
    MapScores {
        material_accuracy: if covered == 0 { 0.0 } else { right as f64 / covered as f64 },
        voxel,
        per_material,
        mean_iou,
        coverage: if gt.is_empty() { 0.0 } else { covered as f64 / gt.len() as f64 },
        map25_material,
        map50_material,
        map25_class,
        map50_class,
        gt_objects: gt_objects.len(),
        detected_objects: estimated_objects.len(),
        map_voxels: pred_votes.len(),
        geometric_agreement: if pred_votes.is_empty() {
            0.0
        } else {
            in_surface as f64 / pred_votes.len() as f64
        },
        ceiling_mean_iou,
        confusion: voxel_confusion(&pred, &gt, &pred_votes),
    }
}

/// Which voxels hold map points and which hold ground-truth surface (object or room).
struct Occupancy<'a> {
    map: &'a HashMap<VoxelKey, Votes>,
    surface: &'a HashMap<VoxelKey, Votes>,
}

/// Per-material voxel IoU of `pred` against `gt` and their mean over the materials present in
/// the ground truth.
fn material_ious(
    pred: &HashMap<VoxelKey, u8>,
    gt: &HashMap<VoxelKey, u8>,
    gt_objects: &[EvalObject],
    ap25: &BTreeMap<Material, f64>,
    ap50: &BTreeMap<Material, f64>,
    occupancy: &Occupancy,
) -> (Vec<MaterialScore>, f64) {
    let mut per_material = Vec::new();
    for m in Material::WITH_OTHER {
        let idx = m.index();
        let g: usize = gt.values().filter(|&&l| l == idx).count();
        let p: usize = pred.values().filter(|&&l| l == idx).count();
        let gt_count = gt_objects.iter().filter(|o| o.material == m).count();
        if g == 0 && p == 0 && gt_count == 0 {
            continue;
        }
        let inter = gt.iter().filter(|(k, l)| **l == idx && pred.get(*k) == Some(&idx)).count();
        let union = g + p - inter;
        let mut errors = VoxelErrors::default();
        for (k, _) in gt.iter().filter(|(k, l)| **l == idx && pred.get(*k) != Some(&idx)) {
            match pred.get(k) {
                Some(_) => errors.missed_other_material += 1,
                None if occupancy.map.contains_key(k) => errors.missed_unlabelled += 1,
                None => errors.missed_unmapped += 1,
            }
        }
        for (k, _) in pred.iter().filter(|(k, l)| **l == idx && gt.get(*k) != Some(&idx)) {
            match gt.get(k) {
                Some(_) => errors.false_on_other_object += 1,
                None if occupancy.surface.contains_key(k) => errors.false_on_background += 1,
                None => errors.false_off_surface += 1,
            }
        }
        per_material.push(MaterialScore {
            material: m,
            gt_voxels: g,
            pred_voxels: p,
            iou: if union > 0 { inter as f64 / union as f64 } else { 0.0 },
            gt_objects: gt_count,
            ap25: ap25.get(&m).copied(),
            ap50: ap50.get(&m).copied(),
            errors,
            ceiling_iou: 0.0,
        });
    }
    let present: Vec<f64> = per_material.iter().filter(|s| s.gt_voxels > 0).map(|s| s.iou).collect();
    let mean_iou = if present.is_empty() { 0.0 } else { present.iter().sum::<f64>() / present.len() as f64 };
    (per_material, mean_iou)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Translation3, UnitQuaternion};

    fn obj(class: &str, m: Material, min: [f32; 3], max: [f32; 3], score: f32) -> EvalObject {
        EvalObject { class: class.into(), material: m, aabb: Aabb::new(min, max), score, points: Vec::new() }
    }

    #[test]
    fn ap_follows_voc_definition() {
        let gts = [
            obj("a", Material::Wood, [0.0; 3], [1.0; 3], 0.0),
            obj("a", Material::Wood, [5.0; 3], [6.0; 3], 0.0),
        ];
        let g: Vec<&EvalObject> = gts.iter().collect();
        // Ranked: hit, miss, hit → recall/precision (0.5,1), (0.5,0.5), (1,2/3) → AP = 0.5·1 + 0.5·2/3.
        let preds = [
            obj("a", Material::Wood, [0.0; 3], [1.0; 3], 0.9),
            obj("a", Material::Wood, [9.0; 3], [9.5; 3], 0.8),
            obj("a", Material::Wood, [5.05; 3], [6.0; 3], 0.7),
        ];
        let p: Vec<&EvalObject> = preds.iter().collect();
        let ap = average_precision(&p, &g, 0.5).unwrap();
        assert!((ap - (0.5 + 0.5 * 2.0 / 3.0)).abs() < 1e-9, "{ap}");
        assert_eq!(average_precision(&p, &[], 0.5), None);
    }

    #[test]
    fn object_boxes_are_remade_from_aligned_points() {
        // A 1 m cube of points, in a map frame turned 30° about z from the ground truth's: its
        // map-frame box is inflated, and the box of that box's turned corners more so (IoU < 0.5
        // with the true box); the box of its aligned points is the true box.
        let turn = Isometry3::from_parts(
            Translation3::identity(),
            UnitQuaternion::from_euler_angles(0.0, 0.0, std::f64::consts::FRAC_PI_6),
        );
        let pts: Vec<[f32; 3]> = (0..1000)
            .map(|i| [(i % 10) as f32 / 9.0, ((i / 10) % 10) as f32 / 9.0, (i / 100) as f32 / 9.0])
            .map(|p| {
                let q = turn.inverse() * Point3::new(p[0] as f64, p[1] as f64, p[2] as f64);
                [q.x as f32, q.y as f32, q.z as f32]
            })
            .collect();
        let map_box = Aabb::from_percentiles(&pts, 0.0, 1.0).unwrap();
        let gts = [obj("a", Material::Wood, [0.0; 3], [1.0; 3], 0.0)];
        let mut pred = obj("a", Material::Wood, map_box.min, map_box.max, 0.9);
        let corners = evaluate_map(&[], std::slice::from_ref(&pred), &[], &gts, &turn, 0.05);
        assert!(corners.map50_material < 1.0, "{}", corners.map50_material);
        pred.points = pts;
        let remade = evaluate_map(&[], &[pred], &[], &gts, &turn, 0.05);
        assert_eq!(remade.map50_material, 1.0);
    }

    #[test]
    fn iou_per_material_after_alignment() {
        // Ground truth: a 20 cm wooden plate of points at z = 0; the estimate is the same plate
        // shifted by 1 m in x with half of it labelled metal; alignment undoes the shift.
        let plate = |dx: f32, m: &dyn Fn(f32) -> Material| -> Vec<LabelledPoint> {
            let mut v = Vec::new();
            for i in 0..20 {
                for j in 0..20 {
                    let x = i as f32 * 0.01 + 0.001;
                    v.push(LabelledPoint {
                        p: [x + dx, j as f32 * 0.01 + 0.001, 0.001],
                        material: m(x).index(),
                    });
                }
            }
            v
        };
        let gt = plate(0.0, &|_| Material::Wood);
        let est = plate(1.0, &|x| if x < 0.1 { Material::Wood } else { Material::Metal });
        let align = Isometry3::from_parts(Translation3::new(-1.0, 0.0, 0.0), UnitQuaternion::identity());
        let gto = [obj("plate", Material::Wood, [0.0; 3], [0.2, 0.2, 0.01], 0.0)];
        let eso = [obj("plate", Material::Wood, [1.0, 0.0, 0.0], [1.2, 0.2, 0.01], 0.8)];
        let s = evaluate_map(&est, &eso, &gt, &gto, &align, 0.05);
        let wood = s.per_material.iter().find(|m| m.material == Material::Wood).unwrap();
        // 4×4 voxels in GT; estimate labels the first two columns wood: IoU 8/16.
        assert_eq!(wood.gt_voxels, 16);
        assert!((wood.iou - 0.5).abs() < 1e-9, "{wood:?}");
        assert_eq!(wood.errors, VoxelErrors { missed_other_material: 8, ..Default::default() });
        let metal = s.per_material.iter().find(|m| m.material == Material::Metal).unwrap();
        assert_eq!(metal.iou, 0.0);
        assert_eq!(metal.errors, VoxelErrors { false_on_other_object: 8, ..Default::default() });
        assert!((s.mean_iou - 0.5).abs() < 1e-9);
        assert_eq!(s.coverage, 1.0);
        assert_eq!(s.map50_material, 1.0);
        assert_eq!(wood.ap25, Some(1.0));
        // Rows wood, background; columns metal, wood (taxonomy order), unlabelled, unmapped.
        assert_eq!(s.confusion.truth, ["wood", "background"]);
        assert_eq!(s.confusion.predicted, ["metal", "wood", "unlabelled", "unmapped"]);
        assert_eq!(s.confusion.counts, vec![vec![8, 8, 0, 0], vec![0, 0, 0, 0]]);
    }

    #[test]
    fn the_voxel_confusion_counts_unmapped_unlabelled_and_background() {
        let at = |x: f32, m: Material| LabelledPoint { p: [x, 0.01, 0.01], material: m.index() };
        // Ground truth: glass at voxels 0, 1, 2. Map: voxel 0 glass, voxel 1 a point without a
        // label, voxel 2 nothing, voxel 3 (no ground truth) glass.
        let gt = [at(0.01, Material::Glass), at(0.06, Material::Glass), at(0.11, Material::Glass)];
        let est = [at(0.01, Material::Glass), at(0.06, Material::Unlabeled), at(0.16, Material::Glass)];
        let s = evaluate_map(&est, &[], &gt, &[], &Isometry3::identity(), 0.05);
        assert_eq!(s.confusion.truth, ["glass", "background"]);
        assert_eq!(s.confusion.counts, vec![vec![1, 1, 1], vec![1, 0, 0]]);
    }
}
