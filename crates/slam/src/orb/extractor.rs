//! The ORB extractor as ORB-SLAM configures it (Mur-Artal et al. 2015, §III-A): FAST corners on
//! an image pyramid, two thresholds per grid cell, quadtree distribution per level, intensity
//! centroid orientation and steered BRIEF on the blurred level.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::descriptor::{self, Descriptor};
use super::fast;
use super::image::GrayImage;
use super::orientation::{self, HALF_PATCH};
use super::quadtree::{self, Candidate};

/// Pixels of border every level keeps around the detection area (ORB-SLAM's EDGE_THRESHOLD):
/// enough for the rotated BRIEF pattern (≤ 13·√2 ≈ 18.4 px) around a keypoint.
pub const EDGE_THRESHOLD: usize = 19;

/// The smallest image side (pixels) with any room for a keypoint: FAST's search area, which keeps
/// `EDGE_THRESHOLD − 3` from each border, must be wider than 6 pixels.
pub const MIN_IMAGE_SIDE: usize = 2 * EDGE_THRESHOLD + 1;

/// ORB extractor settings (`[orb]` in `configs/slam.toml`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OrbConfig {
    /// Features wanted over all levels (ORB-SLAM2 TUM: 1000 at 640×480).
    pub n_features: usize,
    /// Scale between consecutive pyramid levels (1.2).
    pub scale_factor: f32,
    /// Pyramid levels (8).
    pub n_levels: usize,
    /// FAST threshold tried first in every cell (20).
    pub ini_th_fast: u8,
    /// FAST threshold used in cells where the first found nothing (7).
    pub min_th_fast: u8,
    /// Side of the detection grid cells in pixels (30).
    pub cell_size: usize,
    /// Gaussian blur before the BRIEF tests: kernel size (7) and σ (2).
    pub blur_ksize: usize,
    pub blur_sigma: f32,
}

/// One ORB keypoint. Coordinates are in level-0 pixels; `angle` in degrees.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct KeyPoint {
    pub x: f32,
    pub y: f32,
    pub level: usize,
    pub angle: f32,
    pub response: f32,
}

/// The scale pyramid's per-level factors (`scale_factor^level`) and their squares, which the
/// tracker uses for search radii and the information matrices (σ² = s^{2·level}).
#[derive(Debug, Clone, PartialEq)]
pub struct ScalePyramid {
    pub scale: Vec<f32>,
    pub sigma2: Vec<f32>,
    pub scale_factor: f32,
}

impl ScalePyramid {
    pub fn new(scale_factor: f32, n_levels: usize) -> ScalePyramid {
        let scale: Vec<f32> = (0..n_levels).map(|l| scale_factor.powi(l as i32)).collect();
        let sigma2 = scale.iter().map(|s| s * s).collect();
        ScalePyramid { scale, sigma2, scale_factor }
    }
    pub fn n_levels(&self) -> usize {
        self.scale.len()
    }
}

/// Extracts ORB keypoints and descriptors; holds the precomputed per-level quotas.
#[derive(Debug, Clone)]
pub struct OrbExtractor {
    pub config: OrbConfig,
    pub pyramid: ScalePyramid,
    features_per_level: Vec<usize>,
    u_max: [isize; HALF_PATCH + 1],
}

impl OrbConfig {
    pub fn init(&self) -> OrbExtractor {
        let n = self.n_levels.max(1);
        // Features per level decay geometrically with the level's area share
        // (N·(1−1/s)/(1−(1/s)^n) at level 0, ×1/s per level), the last level takes the rest.
        let f = 1.0 / self.scale_factor;
        let mut per = Vec::with_capacity(n);
        let mut desired = self.n_features as f32 * (1.0 - f) / (1.0 - f.powi(n as i32));
        let mut sum = 0usize;
        for _ in 0..n - 1 {
            let k = desired.round() as usize;
            per.push(k);
            sum += k;
            desired *= f;
        }
        per.push(self.n_features.saturating_sub(sum));
        OrbExtractor {
            config: self.clone(),
            pyramid: ScalePyramid::new(self.scale_factor, n),
            features_per_level: per,
            u_max: orientation::u_max(),
        }
    }
}

impl OrbExtractor {
    /// The padded pyramid levels of `image` (level 0 first).
    pub fn build_pyramid(&self, image: &GrayImage) -> Vec<GrayImage> {
        let mut levels = Vec::with_capacity(self.pyramid.n_levels());
        let base = if image.border == EDGE_THRESHOLD {
            image.clone()
        } else {
            GrayImage::from_pixels(image.width, image.height, &image.interior(), EDGE_THRESHOLD)
        };
        levels.push(base);
        for l in 1..self.pyramid.n_levels() {
            let s = self.pyramid.scale[l];
            let w = (image.width as f32 / s).round() as usize;
            let h = (image.height as f32 / s).round() as usize;
            if w < 2 * EDGE_THRESHOLD || h < 2 * EDGE_THRESHOLD {
                break;
            }
            let next = levels[l - 1].resized(w, h);
            levels.push(next);
        }
        levels
    }

    /// Keypoints (level-0 coordinates) and their descriptors, in matching order. Levels are
    /// independent once the pyramid is built, so they run in parallel (rayon); the output order
    /// (level by level) does not depend on the scheduling.
    pub fn extract(&self, image: &GrayImage) -> (Vec<KeyPoint>, Vec<Descriptor>) {
        let levels = self.build_pyramid(image);
        let per_level: Vec<(Vec<KeyPoint>, Vec<Descriptor>)> =
            levels.par_iter().enumerate().map(|(l, img)| self.extract_level(image, l, img)).collect();
        let mut kps = Vec::with_capacity(self.config.n_features + 64);
        let mut descs = Vec::with_capacity(self.config.n_features + 64);
        for (k, d) in per_level {
            kps.extend(k);
            descs.extend(d);
        }
        (kps, descs)
    }

    fn extract_level(
        &self,
        image: &GrayImage,
        l: usize,
        img: &GrayImage,
    ) -> (Vec<KeyPoint>, Vec<Descriptor>) {
        let found = self.detect_level(img, self.features_per_level[l]);
        let blurred = img.gaussian_blur(self.config.blur_ksize, self.config.blur_sigma);
        // Level pixel centres map to level 0 through the actual resize ratio (the level size
        // is rounded): x₀ = (x_l + ½)·W/w_l − ½.
        let sx = image.width as f32 / img.width as f32;
        let sy = image.height as f32 / img.height as f32;
        let mut kps = Vec::with_capacity(found.len());
        let mut descs = Vec::with_capacity(found.len());
        for c in found {
            let (x, y) = (c.x as isize, c.y as isize);
            let angle = orientation::ic_angle(img, x, y, &self.u_max);
            descs.push(descriptor::compute(&blurred, x, y, angle));
            let (x0, y0) = ((c.x + 0.5) * sx - 0.5, (c.y + 0.5) * sy - 0.5);
            kps.push(KeyPoint { x: x0, y: y0, level: l, angle, response: c.response });
        }
        (kps, descs)
    }

    /// FAST corners of one level with the two-threshold cell scheme, non-maximum suppressed in
    /// 3×3 and distributed by the quadtree to about `target`.
    fn detect_level(&self, img: &GrayImage, target: usize) -> Vec<Candidate> {
        // Detection area: EDGE_THRESHOLD − 3 from the border (FAST's own radius is 3).
        if img.width < MIN_IMAGE_SIDE || img.height < MIN_IMAGE_SIDE {
            return Vec::new();
        }
        let (x0, y0) = (EDGE_THRESHOLD - 3, EDGE_THRESHOLD - 3);
        let (x1, y1) = (img.width + 3 - EDGE_THRESHOLD, img.height + 3 - EDGE_THRESHOLD);
        if x1 <= x0 + 6 || y1 <= y0 + 6 || target == 0 {
            return Vec::new();
        }
        let (w, h) = (x1 - x0, y1 - y0);
        let scores = fast::score_map(img, x0, y0, x1, y1, self.config.min_th_fast);
        // 3×3 non-maximum suppression once for the whole level: only strict local maxima keep
        // their score.
        let scores = fast::local_maxima(&scores, w, h);
        // FAST needs 3 pixels around the corner: keep corners inside the area shrunk by 3.
        let cell = self.config.cell_size.max(8);
        let mut cands = Vec::new();
        let (in0, in_x1, in_y1) = (3usize, w - 3, h - 3);
        let mut cy = in0;
        while cy < in_y1 {
            let cy1 = (cy + cell).min(in_y1);
            let mut cx = in0;
            while cx < in_x1 {
                let cx1 = (cx + cell).min(in_x1);
                for th in [self.config.ini_th_fast, self.config.min_th_fast] {
                    let before = cands.len();
                    // Scores of 0 are never corners, whatever the threshold.
                    let th = th.max(1);
                    for y in cy..cy1 {
                        let row = &scores[y * w + cx..y * w + cx1];
                        for (dx, &s) in row.iter().enumerate() {
                            let x = cx + dx;
                            if s >= th {
                                cands.push(Candidate {
                                    x: (x + x0) as f32,
                                    y: (y + y0) as f32,
                                    response: s as f32,
                                });
                            }
                        }
                    }
                    if cands.len() > before {
                        break;
                    }
                }
                cx = cx1;
            }
            cy = cy1;
        }
        quadtree::distribute(cands, x0 as f32, y0 as f32, x1 as f32, y1 as f32, target)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every image size, down to one pixel, gives features or none, never a panic.
    #[test]
    fn tiny_images_give_no_features_and_no_panic() {
        let extractor = OrbConfig {
            n_features: 500,
            scale_factor: 1.2,
            n_levels: 8,
            ini_th_fast: 20,
            min_th_fast: 7,
            cell_size: 30,
            blur_ksize: 7,
            blur_sigma: 2.0,
        }
        .init();
        for (w, h) in [(1, 1), (16, 12), (30, 30), (38, 38), (39, 39), (40, 30), (64, 48), (80, 60)] {
            let mut state = 7u32;
            let pixels: Vec<u8> = (0..w * h)
                .map(|_| {
                    state = state.wrapping_mul(1_103_515_245).wrapping_add(12_345);
                    (state >> 24) as u8
                })
                .collect();
            let img = GrayImage::from_pixels(w, h, &pixels, EDGE_THRESHOLD);
            let (kps, descs) = extractor.extract(&img);
            assert_eq!(kps.len(), descs.len(), "{w}×{h}");
            if w < MIN_IMAGE_SIDE || h < MIN_IMAGE_SIDE {
                assert!(kps.is_empty(), "{w}×{h}: {} features", kps.len());
            }
        }
    }
}
