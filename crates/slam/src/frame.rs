//! A tracked frame: ORB keypoints with their depth turned into "stereo-like" keypoints
//! (Mur-Artal & Tardós 2017, §III-A): a keypoint `(u_L, v_L)` with depth `d` gets a virtual right
//! coordinate `u_R = u_L − b·f_x / d`, so RGB-D and stereo share one error model.

use super::bow::{BowVector, FeatureVector, Vocabulary};
use matmap_data::depth_fit::{fit_depth, step_tolerance};
use matmap_data::frame::{Camera, RgbdFrame};
use nalgebra::{Isometry3, Point3, Vector3};

use super::error::SlamError;
use super::map::MapPointId;
use super::orb::{Descriptor, GrayImage, KeyPoint, OrbExtractor};

/// Cells of the keypoint grid (ORB-SLAM: 64 × 48 over the image) for radius searches.
const GRID_COLS: usize = 64;
const GRID_ROWS: usize = 48;

/// Keypoint indices bucketed by image cell.
#[derive(Debug, Clone, Default)]
pub struct KeyPointGrid {
    cell_w: f32,
    cell_h: f32,
    cells: Vec<Vec<usize>>,
}

impl KeyPointGrid {
    pub fn new(kps: &[KeyPoint], width: u32, height: u32) -> Self {
        let cell_w = width as f32 / GRID_COLS as f32;
        let cell_h = height as f32 / GRID_ROWS as f32;
        let mut cells = vec![Vec::new(); GRID_COLS * GRID_ROWS];
        for (i, k) in kps.iter().enumerate() {
            let cx = ((k.x / cell_w) as usize).min(GRID_COLS - 1);
            let cy = ((k.y / cell_h) as usize).min(GRID_ROWS - 1);
            cells[cy * GRID_COLS + cx].push(i);
        }
        KeyPointGrid { cell_w, cell_h, cells }
    }

    /// Indices of keypoints within `r` pixels (square window) of (x, y) whose level lies in
    /// `[min_level, max_level]`.
    pub fn in_area(
        &self,
        kps: &[KeyPoint],
        x: f32,
        y: f32,
        r: f32,
        min_level: usize,
        max_level: usize,
    ) -> Vec<usize> {
        let mut out = Vec::new();
        if self.cells.is_empty() || !x.is_finite() || !y.is_finite() {
            return out;
        }
        let c0 = ((x - r) / self.cell_w).floor().max(0.0) as usize;
        let c1 = (((x + r) / self.cell_w).floor().max(0.0) as usize).min(GRID_COLS - 1);
        let r0 = ((y - r) / self.cell_h).floor().max(0.0) as usize;
        let r1 = (((y + r) / self.cell_h).floor().max(0.0) as usize).min(GRID_ROWS - 1);
        if c0 > c1 || r0 > r1 {
            return out;
        }
        for row in r0..=r1 {
            for col in c0..=c1 {
                for &i in &self.cells[row * GRID_COLS + col] {
                    let k = &kps[i];
                    if k.level >= min_level
                        && k.level <= max_level
                        && (k.x - x).abs() < r
                        && (k.y - y).abs() < r
                    {
                        out.push(i);
                    }
                }
            }
        }
        out
    }
}

/// One frame under tracking.
#[derive(Debug, Clone)]
pub struct Frame {
    pub id: usize,
    pub timestamp: f64,
    pub camera: Camera,
    /// `b·f_x` of the virtual stereo rig (metres × pixels).
    pub bf: f64,
    pub keypoints: Vec<KeyPoint>,
    pub descriptors: Vec<Descriptor>,
    /// Depth of each keypoint in metres, 0.0 where invalid.
    pub depth: Vec<f32>,
    /// Virtual right coordinate `u_R`, negative where there is no depth.
    pub u_right: Vec<f32>,
    /// The map point each keypoint is matched to.
    pub map_points: Vec<Option<MapPointId>>,
    /// Observations rejected by the last pose optimisation.
    pub outlier: Vec<bool>,
    /// World → camera pose, once tracked.
    pub camera_from_world: Option<Isometry3<f64>>,
    pub grid: KeyPointGrid,
    /// Bag-of-words vector and direct index (empty until [`Frame::compute_bow`]).
    pub bow: BowVector,
    pub features: FeatureVector,
}

impl Frame {
    /// Extracts ORB features from `rgbd` and attaches depth, denoised by a local plane fit of
    /// `depth_fit.0` pixels at a per-step tolerance of `depth_fit.1` (`[tracking]
    /// depth_fit_radius`, `depth_fit_tolerance`). Fails when the depth buffer does not match the
    /// image or the image does not match the camera.
    pub fn new(
        id: usize,
        rgbd: &RgbdFrame,
        camera: &Camera,
        bf: f64,
        depth_fit: (u32, f32),
        extractor: &OrbExtractor,
    ) -> Result<Frame, SlamError> {
        let (w, h) = (rgbd.width(), rgbd.height());
        let fail = |message: String| SlamError::Frame { timestamp: rgbd.timestamp, message };
        if (w, h) != (camera.width, camera.height) {
            return Err(fail(format!(
                "image is {w}×{h} but the camera is {}×{}",
                camera.width, camera.height
            )));
        }
        let min = super::orb::extractor::MIN_IMAGE_SIDE as u32;
        if w < min || h < min {
            return Err(fail(format!(
                "image is {w}×{h}: ORB features need at least {min}×{min} pixels (use a larger camera resolution)"
            )));
        }
        if rgbd.depth.len() != (w * h) as usize {
            return Err(fail(format!("depth has {} values for a {w}×{h} image", rgbd.depth.len())));
        }
        let gray = GrayImage::from_rgb(&rgbd.rgb, super::orb::extractor::EDGE_THRESHOLD);
        let (keypoints, descriptors) = extractor.extract(&gray);
        let mut depth = Vec::with_capacity(keypoints.len());
        let mut u_right = Vec::with_capacity(keypoints.len());
        for k in &keypoints {
            let (u, v) = ((k.x.round() as u32).min(w - 1), (k.y.round() as u32).min(h - 1));
            match rgbd.depth_at(u, v) {
                Some(d) => {
                    let step = step_tolerance(depth_fit.1, d, camera.fx as f32);
                    let d = fit_depth(rgbd, u, v, d, depth_fit.0, step);
                    depth.push(d);
                    u_right.push(k.x - (bf / d as f64) as f32);
                }
                None => {
                    depth.push(0.0);
                    u_right.push(-1.0);
                }
            }
        }
        let n = keypoints.len();
        let grid = KeyPointGrid::new(&keypoints, w, h);
        Ok(Frame {
            id,
            timestamp: rgbd.timestamp,
            camera: *camera,
            bf,
            keypoints,
            descriptors,
            depth,
            u_right,
            map_points: vec![None; n],
            outlier: vec![false; n],
            camera_from_world: None,
            grid,
            bow: BowVector::new(),
            features: FeatureVector::new(),
        })
    }

    /// Words of the frame's descriptors (for place recognition and BoW-restricted matching).
    pub fn compute_bow(&mut self, vocabulary: &Vocabulary, direct_level: usize) {
        (self.bow, self.features) = vocabulary.transform(&self.descriptors, direct_level);
    }

    pub fn len(&self) -> usize {
        self.keypoints.len()
    }

    pub fn is_empty(&self) -> bool {
        self.keypoints.is_empty()
    }

    /// Keypoint `i` back-projected into the camera frame, when it has depth.
    pub fn point_camera(&self, i: usize) -> Option<Vector3<f64>> {
        let z = self.depth[i] as f64;
        (z > 0.0).then(|| {
            let k = &self.keypoints[i];
            Vector3::from(self.camera.back_project(k.x as f64, k.y as f64, z))
        })
    }

    /// Keypoint `i` back-projected into the world frame (needs the pose and depth).
    pub fn point_world(&self, i: usize) -> Option<Vector3<f64>> {
        let pc = self.point_camera(i)?;
        Some(self.camera_from_world?.inverse_transform_point(&Point3::from(pc)).coords)
    }

    /// Number of keypoints with valid depth.
    pub fn n_with_depth(&self) -> usize {
        self.depth.iter().filter(|&&d| d > 0.0).count()
    }
}
