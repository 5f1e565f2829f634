//! The map job (paper Algorithm 1 end to end): an RGB-D sequence, camera poses from SLAM or
//! ground truth, detections from a file, from a file re-classified by a material classifier, or
//! from detector + classifier checkpoints, into the semantic map and its folder. `matmap map` and
//! `matmap demo` both run it.

use std::path::{Path, PathBuf};

use matmap_data::RgbdSource;
use matmap_data::detections::{DetectionSource, FileDetections, read_detections};
use matmap_data::trajectory::StampedPose;
use matmap_mapping::MappingConfig;
use matmap_mapping::pipeline::{
    GroundTruthPoses, MapRun, PoseSource, RunOptions, SlamPoses, run_mapping, write_map_folder,
};
use matmap_model::BackendKind;
use matmap_perception::{CheckpointDetections, ClassifiedBoxes, DetectorOptions, MaterialClassifier};
use matmap_slam::{Slam, SlamConfig};

use crate::error::{PipelineError, Result};

/// Ground-truth poses are matched to frames within this many seconds (TUM's association window).
pub const GROUND_TRUTH_TOLERANCE_S: f64 = 0.02;

/// Where the camera poses come from.
#[derive(Debug, Clone)]
pub enum PoseInput {
    /// matmap's RGB-D SLAM: it also decides the keyframes and corrects their poses.
    Slam(Box<SlamConfig>),
    /// A ground-truth trajectory, looked up at the nearest stamp.
    GroundTruth(Vec<StampedPose>),
}

/// Where the detections come from.
#[derive(Debug, Clone)]
pub enum DetectionInput {
    /// A `detections.jsonl` (from `matmap detect`, the synthetic world, or any detector).
    File(PathBuf),
    /// A `detections.jsonl` whose boxes a material classifier checkpoint re-classifies.
    FileClassified { file: PathBuf, classifier: PathBuf },
    /// Detector + classifier checkpoints run on every keyframe (the paper's OBJ + MCN);
    /// `conf` overrides the detector's confidence threshold.
    Checkpoints { detector: PathBuf, classifier: PathBuf, conf: Option<f32> },
}

/// One map of one sequence.
#[derive(Debug, Clone)]
pub struct MapJob {
    pub mapping: MappingConfig,
    pub poses: PoseInput,
    pub detections: DetectionInput,
    /// The backend the networks run on (unused for detections read from a file).
    pub backend: BackendKind,
}

impl MapJob {
    /// The pose source for a sequence seen by `camera`.
    pub fn pose_source(&self, camera: matmap_data::Camera) -> Box<dyn PoseSource> {
        match &self.poses {
            PoseInput::Slam(cfg) => Box::new(SlamPoses::new(Slam::new(cfg, camera))),
            PoseInput::GroundTruth(gt) => {
                Box::new(GroundTruthPoses::new(gt.clone(), GROUND_TRUTH_TOLERANCE_S))
            }
        }
    }

    /// The detection source for a sequence seen by `camera`; opens the checkpoints it names.
    pub fn detection_source(&self, camera: matmap_data::Camera) -> Result<Box<dyn DetectionSource>> {
        let tolerance = self.mapping.keyframes.detection_time_tolerance;
        let file = |p: &Path| -> Result<FileDetections> {
            let frames = read_detections(p)?;
            if frames.iter().all(|f| f.detections.is_empty()) {
                // A map without any box can label nothing: said now, before the run.
                return Err(matmap_data::DataError::format(
                    p,
                    format!(
                        "holds no detection ({} frames, all empty): nothing to label the map with",
                        frames.len()
                    ),
                )
                .into());
            }
            Ok(FileDetections::new(frames, tolerance))
        };
        Ok(match &self.detections {
            DetectionInput::File(p) => Box::new(file(p)?),
            DetectionInput::FileClassified { file: p, classifier } => {
                let boxes = Box::new(file(p)?);
                let device = self.backend.device()?;
                let classifier = MaterialClassifier::open(classifier, &device)?;
                Box::new(ClassifiedBoxes::new(boxes, classifier, camera, &device))
            }
            DetectionInput::Checkpoints { detector, classifier, conf } => {
                Box::new(open_checkpoints(detector, classifier, *conf, camera, self.backend)?)
            }
        })
    }

    /// A fingerprint of what this job maps from: the sequence (camera, frame count), the pose
    /// source (SLAM, or every ground-truth pose) and the detection source (the bytes of the
    /// detections file and of the checkpoints' `model.json` and weights). `map.state` stores it,
    /// so `--resume` refuses a state made from other inputs.
    pub fn inputs_fingerprint(
        &self,
        camera: &matmap_data::Camera,
        frames_hint: Option<usize>,
    ) -> Result<u64> {
        let mut bytes: Vec<u8> = format!("{camera:?} {frames_hint:?}").into_bytes();
        match &self.poses {
            PoseInput::Slam(cfg) => bytes.extend(format!("slam {cfg:?}").bytes()),
            PoseInput::GroundTruth(gt) => {
                bytes.extend(b"groundtruth");
                for p in gt {
                    bytes.extend(p.timestamp.to_le_bytes());
                    bytes.extend(p.world_from_camera.translation.vector.iter().flat_map(|v| v.to_le_bytes()));
                    bytes.extend(p.world_from_camera.rotation.coords.iter().flat_map(|v| v.to_le_bytes()));
                }
            }
        }
        let file = |p: &Path, bytes: &mut Vec<u8>| -> Result<()> {
            let content = std::fs::read(p).map_err(|e| PipelineError::io(p, e))?;
            bytes.extend(matmap_data::manifest::fnv1a64(&content).to_le_bytes());
            Ok(())
        };
        let checkpoint = |dir: &Path, bytes: &mut Vec<u8>| -> Result<()> {
            let dir = matmap_model::checkpoint::resolve_dir(dir);
            file(&dir.join(matmap_model::checkpoint::META_FILE), bytes)?;
            file(&dir.join(matmap_model::checkpoint::WEIGHTS_FILE), bytes)
        };
        match &self.detections {
            DetectionInput::File(p) => file(p, &mut bytes)?,
            DetectionInput::FileClassified { file: p, classifier } => {
                file(p, &mut bytes)?;
                checkpoint(classifier, &mut bytes)?;
            }
            DetectionInput::Checkpoints { detector, classifier, conf } => {
                checkpoint(detector, &mut bytes)?;
                checkpoint(classifier, &mut bytes)?;
                bytes.extend(format!("{conf:?}").bytes());
            }
        }
        Ok(matmap_data::manifest::fnv1a64(&bytes))
    }

    /// Maps `source` into the map folder `out`; `progress(frames_read, frames_hint)` after every
    /// frame. The folder is created once every input opened without error (so that `map.state`
    /// checkpoints can go there), and the map folder is written at the end.
    pub fn run_into(
        &self,
        source: &mut dyn RgbdSource,
        mut options: RunOptions,
        out: &Path,
        progress: impl FnMut(usize, Option<usize>),
    ) -> Result<MapRun> {
        let camera = source.camera();
        options.inputs_hash = self.inputs_fingerprint(&camera, source.len_hint())?;
        let mut poses = self.pose_source(camera);
        let mut detections = self.detection_source(camera)?;
        std::fs::create_dir_all(out).map_err(|e| PipelineError::io(out, e))?;
        let run = run_mapping(
            source,
            poses.as_mut(),
            detections.as_mut(),
            self.mapping.clone(),
            options,
            progress,
        )?;
        write_map_folder(out, &run)?;
        Ok(run)
    }
}

/// Detector + classifier checkpoints on the backend's device, as `matmap detect` and the map job
/// open them.
pub fn open_checkpoints(
    detector: &Path,
    classifier: &Path,
    conf: Option<f32>,
    camera: matmap_data::Camera,
    backend: BackendKind,
) -> Result<CheckpointDetections> {
    let options = DetectorOptions { conf_threshold: conf };
    Ok(CheckpointDetections::open(detector, classifier, &options, camera, &backend.device()?)?)
}
