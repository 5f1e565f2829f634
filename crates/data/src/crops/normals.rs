//! Surface normals from depth gradients.
//!
//! Each valid pixel is back-projected with the crop's pinhole intrinsics, and the normal is the
//! cross product of the horizontal and vertical 3D tangents (central differences where both
//! neighbours are valid, one-sided otherwise). Working on back-projected points, not on raw
//! `∂z/∂u`, makes the normal of a plane exactly constant under perspective. Normals face the
//! camera (`n · P < 0`). Neighbours across a depth edge are not treated specially: masked crops
//! have their background removed before this runs.

use super::depth_map::CropIntrinsics;

/// Unit normals, row-major; `None` where the pixel or all its neighbours along an axis are invalid.
pub fn surface_normals(
    depth: &[f32],
    width: usize,
    height: usize,
    k: &CropIntrinsics,
) -> Vec<Option<[f32; 3]>> {
    let points: Vec<Option<[f32; 3]>> = depth
        .iter()
        .enumerate()
        .map(|(i, &z)| (z > 0.0).then(|| k.back_project((i % width) as f32, (i / width) as f32, z)))
        .collect();
    let mut out = vec![None; width * height];
    for y in 0..height {
        for x in 0..width {
            let i = y * width + x;
            let Some(p) = points[i] else { continue };
            let left = if x > 0 { points[i - 1] } else { None };
            let right = if x + 1 < width { points[i + 1] } else { None };
            let up = if y > 0 { points[i - width] } else { None };
            let down = if y + 1 < height { points[i + width] } else { None };
            let (Some(tu), Some(tv)) = (tangent(left, p, right), tangent(up, p, down)) else { continue };
            let mut n = cross(tu, tv);
            let len = dot(n, n).sqrt();
            if !(len > 0.0 && len.is_finite()) {
                continue;
            }
            n = [n[0] / len, n[1] / len, n[2] / len];
            if dot(n, p) > 0.0 {
                n = [-n[0], -n[1], -n[2]];
            }
            out[i] = Some(n);
        }
    }
    out
}

fn tangent(prev: Option<[f32; 3]>, p: [f32; 3], next: Option<[f32; 3]>) -> Option<[f32; 3]> {
    match (prev, next) {
        (Some(a), Some(b)) => Some(sub(b, a)),
        (None, Some(b)) => Some(sub(b, p)),
        (Some(a), None) => Some(sub(p, a)),
        (None, None) => None,
    }
}

fn sub(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn cross(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

pub(crate) fn dot(a: [f32; 3], b: [f32; 3]) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
