//! VOXM, the voxel-based matching component (paper §III-D, Algorithm 1 lines "Divide P into a voxel
//! grid V ... for each voxel find the closest 3D bounding box").
//!
//! Each map point falls in one voxel of size `voxm.voxel`. Each voxel takes the closest object box:
//! the smallest box containing its centroid (nested boxes: the more specific object wins), else the
//! nearest box within `max_box_distance`, else none. The paper's mapping M : b → V (the voxel that
//! holds the majority of a box's points) is kept per object as its anchor voxel; MSCC clusters
//! without a majority label fall back to the object whose anchor they contain.

use std::collections::HashMap;

use nalgebra::{Matrix3, SymmetricEigen, Vector3};

use super::aabb::Aabb;
use super::config::VoxmConfig;
use super::voxel::{VoxelKey, key_of, neighbour_offsets};

/// One occupied voxel of V with the statistics MSCC needs.
#[derive(Debug, Clone)]
pub struct Voxel {
    pub key: VoxelKey,
    pub points: Vec<usize>,
    pub centroid: [f32; 3],
    pub colour: [f32; 3],
    /// Unit surface normal from the PCA of the voxel's neighbourhood (sign-free).
    pub normal: [f32; 3],
    /// Index of the matched object, if any.
    pub label: Option<usize>,
}

/// The voxel grid V over the map points, matched to the object boxes.
#[derive(Debug, Clone, Default)]
pub struct VoxelMap {
    pub size: f32,
    pub voxels: Vec<Voxel>,
    pub index: HashMap<VoxelKey, usize>,
    /// M: object index → voxel holding the majority of the object's points (paper §III-D).
    pub anchors: HashMap<usize, usize>,
}

/// Builds V over `points` and matches every voxel to the closest of `boxes` (object index, box).
pub fn voxm(points: &[[f32; 3]], colours: &[[u8; 3]], boxes: &[(usize, Aabb)], cfg: &VoxmConfig) -> VoxelMap {
    let size = cfg.voxel;
    let mut index: HashMap<VoxelKey, usize> = HashMap::new();
    let mut voxels: Vec<Voxel> = Vec::new();
    for (i, p) in points.iter().enumerate() {
        let key = key_of(*p, size);
        let vi = *index.entry(key).or_insert_with(|| {
            voxels.push(Voxel {
                key,
                points: Vec::new(),
                centroid: [0.0; 3],
                colour: [0.0; 3],
                normal: [0.0, 0.0, 1.0],
                label: None,
            });
            voxels.len() - 1
        });
        voxels[vi].points.push(i);
    }
    for v in &mut voxels {
        let n = v.points.len() as f32;
        for &i in &v.points {
            for k in 0..3 {
                v.centroid[k] += points[i][k] / n;
                v.colour[k] += colours[i][k] as f32 / n;
            }
        }
    }
    let offsets = neighbour_offsets(26);
    let normals: Vec<[f32; 3]> = voxels
        .iter()
        .map(|v| {
            let mut nb: Vec<[f32; 3]> = v.points.iter().map(|&i| points[i]).collect();
            for o in &offsets {
                let k = [v.key[0] + o[0], v.key[1] + o[1], v.key[2] + o[2]];
                if let Some(&j) = index.get(&k) {
                    nb.extend(voxels[j].points.iter().map(|&i| points[i]));
                }
            }
            pca_normal(&nb)
        })
        .collect();
    for (v, n) in voxels.iter_mut().zip(normals) {
        v.normal = n;
        v.label = closest_box(v.centroid, boxes, cfg.max_box_distance);
    }
    let anchors = anchor_voxels(points, boxes, &index, size);
    VoxelMap { size, voxels, index, anchors }
}

fn closest_box(c: [f32; 3], boxes: &[(usize, Aabb)], max_distance: f32) -> Option<usize> {
    let containing =
        boxes.iter().filter(|(_, b)| b.contains(c)).min_by(|a, b| a.1.volume().total_cmp(&b.1.volume()));
    if let Some((id, _)) = containing {
        return Some(*id);
    }
    boxes
        .iter()
        .map(|(id, b)| (*id, b.distance(c)))
        .filter(|(_, d)| *d <= max_distance)
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(id, _)| id)
}

/// M : b → V — for each box, the voxel containing most of the map points inside the box.
fn anchor_voxels(
    points: &[[f32; 3]],
    boxes: &[(usize, Aabb)],
    index: &HashMap<VoxelKey, usize>,
    size: f32,
) -> HashMap<usize, usize> {
    let mut out = HashMap::new();
    for (id, b) in boxes {
        let mut counts: HashMap<usize, usize> = HashMap::new();
        for p in points.iter().filter(|p| b.contains(**p)) {
            if let Some(&vi) = index.get(&key_of(*p, size)) {
                *counts.entry(vi).or_insert(0) += 1;
            }
        }
        if let Some((vi, _)) = counts.into_iter().max_by(|a, b| a.1.cmp(&b.1).then(b.0.cmp(&a.0))) {
            out.insert(*id, vi);
        }
    }
    out
}

/// Normal of the best-fit plane through `pts` (eigenvector of the smallest covariance eigenvalue).
fn pca_normal(pts: &[[f32; 3]]) -> [f32; 3] {
    if pts.len() < 3 {
        return [0.0, 0.0, 1.0];
    }
    let n = pts.len() as f32;
    let mean = pts.iter().fold(Vector3::zeros(), |a, p| a + Vector3::new(p[0], p[1], p[2])) / n;
    let mut cov = Matrix3::<f32>::zeros();
    for p in pts {
        let d = Vector3::new(p[0], p[1], p[2]) - mean;
        cov += d * d.transpose();
    }
    let eig = SymmetricEigen::new(cov / n);
    let (imin, _) = eig
        .eigenvalues
        .iter()
        .enumerate()
        .fold((0, f32::INFINITY), |a, (i, &e)| if e < a.1 { (i, e) } else { a });
    let v = eig.eigenvectors.column(imin);
    let norm = v.norm();
    if norm > 0.0 && norm.is_finite() { [v[0] / norm, v[1] / norm, v[2] / norm] } else { [0.0, 0.0, 1.0] }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn voxels_match_containing_then_nearest_box_and_anchor() {
        // A floor plane (z = 0) and a small cube of points on it.
        let mut pts = Vec::new();
        for i in 0..40 {
            for j in 0..40 {
                pts.push([i as f32 * 0.02, j as f32 * 0.02, 0.0]);
            }
        }
        for i in 0..8 {
            for j in 0..8 {
                pts.push([0.3 + i as f32 * 0.02, 0.3 + j as f32 * 0.02, 0.16]);
            }
        }
        let cols = vec![[100u8, 100, 100]; pts.len()];
        let boxes = vec![(7usize, Aabb::new([0.29, 0.29, 0.1], [0.45, 0.45, 0.2]))];
        let cfg = VoxmConfig { voxel: 0.05, max_box_distance: 0.0 };
        let vm = voxm(&pts, &cols, &boxes, &cfg);
        let labelled: Vec<&Voxel> = vm.voxels.iter().filter(|v| v.label == Some(7)).collect();
        assert!(!labelled.is_empty());
        assert!(labelled.iter().all(|v| v.centroid[2] > 0.1), "floor voxels must stay unlabelled");
        let anchor = &vm.voxels[vm.anchors[&7]];
        assert!(anchor.centroid[2] > 0.1);
        // Floor normals are vertical.
        let floor = vm.voxels.iter().find(|v| v.centroid[2] < 0.01 && v.centroid[0] > 0.6).unwrap();
        assert!(floor.normal[2].abs() > 0.99, "{:?}", floor.normal);
    }
}
