//! Camera poses from a bag, for ground truth: a `geometry_msgs/PoseStamped` topic, or a chain of
//! transforms on `/tf` and `/tf_static` (`tf2_msgs/TFMessage`) from a fixed frame to the camera
//! frame. ROS 1 and ROS 2 bags alike (docs/datasets.md).
//!
//! PoseStamped: Header, Pose (Point position: x y z; Quaternion orientation: x y z w), float64
//! throughout; the pose is the body in `header.frame_id`. TFMessage: TransformStamped[]
//! (Header, string child_frame_id, Transform: Vector3 translation, Quaternion rotation); each
//! transform is the child frame in the parent frame `header.frame_id` (parent_from_child).

use std::collections::{BTreeMap, BTreeSet, HashMap, VecDeque};
use std::path::Path;

use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};

use crate::error::{DataError, Result};
use crate::trajectory::StampedPose;

use super::cdr::CdrReader;
use super::ros1::Ros1Reader;
use super::store::{MessageStore, Serialization};
use super::wire::Wire;

pub const POSE_STAMPED_TYPE: &str = "geometry_msgs/PoseStamped";
pub const TF_MESSAGE_TYPE: &str = "tf2_msgs/TFMessage";
/// The topics a TF chain is read from (dynamic, then static transforms).
pub const TF_TOPICS: [&str; 2] = ["/tf", "/tf_static"];

/// Where the ground-truth poses of a bag are.
#[derive(Debug, Clone, PartialEq)]
pub enum PoseSource {
    /// A `geometry_msgs/PoseStamped` topic: one pose per message, at its header stamp.
    Topic(String),
    /// The transform chain from `parent` (a fixed frame such as `world` or `map`) to `child`
    /// (the camera frame) over `/tf` and `/tf_static`.
    Tf { parent: String, child: String },
}

impl PoseSource {
    /// `PARENT:CHILD` for a TF chain.
    pub fn tf(spec: &str) -> std::result::Result<PoseSource, String> {
        match spec.split_once(':') {
            Some((p, c)) if !p.is_empty() && !c.is_empty() => {
                Ok(PoseSource::Tf { parent: frame_name(p), child: frame_name(c) })
            }
            _ => {
                Err(format!("a TF chain is PARENT:CHILD (e.g. world:camera_rgb_optical_frame), got `{spec}`"))
            }
        }
    }
}

/// One transform of a TFMessage.
#[derive(Debug, Clone, PartialEq)]
pub struct StampedTransform {
    pub stamp: f64,
    pub parent: String,
    pub child: String,
    pub parent_from_child: Isometry3<f64>,
}

/// ROS 1 tf frame ids often start with `/`; tf2 drops it.
fn frame_name(id: &str) -> String {
    id.trim_start_matches('/').to_string()
}

fn isometry<'a>(r: &mut impl Wire<'a>, what: &str) -> Result<Isometry3<f64>> {
    let t: [f64; 3] = r.f64_fixed(&format!("{what} translation"))?;
    let q: [f64; 4] = r.f64_fixed(&format!("{what} rotation"))?;
    let quat = Quaternion::new(q[3], q[0], q[1], q[2]);
    let n = quat.norm();
    if !(n.is_finite() && t.iter().all(|v| v.is_finite()) && (n - 1.0).abs() < 1e-2) {
        return Err(r.err(format!(
            "{what} is not a rigid transform (translation {t:?}, quaternion xyzw {q:?} of norm {n})"
        )));
    }
    Ok(Isometry3::from_parts(Translation3::new(t[0], t[1], t[2]), UnitQuaternion::from_quaternion(quat)))
}

fn pose_from<'a>(r: &mut impl Wire<'a>) -> Result<(f64, Isometry3<f64>)> {
    let h = r.header()?;
    Ok((h.stamp.as_secs_f64(), isometry(r, "pose")?))
}

fn transforms_from<'a>(r: &mut impl Wire<'a>) -> Result<Vec<StampedTransform>> {
    // A TransformStamped takes at least 8 (stamp) + 4 + 4 (two strings) + 56 bytes.
    let n = r.sequence_len("transforms", 72)?;
    (0..n)
        .map(|_| {
            let h = r.header()?;
            let child = r.string("child_frame_id")?;
            let parent_from_child = isometry(r, "transform")?;
            Ok(StampedTransform {
                stamp: h.stamp.as_secs_f64(),
                parent: frame_name(&h.frame_id),
                child: frame_name(&child),
                parent_from_child,
            })
        })
        .collect()
}

/// Decodes a PoseStamped message: (header stamp in seconds, the pose).
pub fn decode_pose_stamped(
    ser: Serialization,
    data: &[u8],
    origin: &Path,
    what: &str,
) -> Result<(f64, Isometry3<f64>)> {
    match ser {
        Serialization::Ros1 => pose_from(&mut Ros1Reader::new(data, origin, what)),
        Serialization::Cdr => pose_from(&mut CdrReader::new(data, origin, what)?),
    }
}

/// Decodes a TFMessage.
pub fn decode_tf_message(
    ser: Serialization,
    data: &[u8],
    origin: &Path,
    what: &str,
) -> Result<Vec<StampedTransform>> {
    match ser {
        Serialization::Ros1 => transforms_from(&mut Ros1Reader::new(data, origin, what)),
        Serialization::Cdr => transforms_from(&mut CdrReader::new(data, origin, what)?),
    }
}

/// The poses of `source`, sorted by stamp; an error names the bag and says what is missing.
pub fn read_poses<S: MessageStore>(bag: &mut S, source: &PoseSource) -> Result<Vec<StampedPose>> {
    let ser = bag.serialization();
    let origin = bag.origin().to_path_buf();
    let mut poses = match source {
        PoseSource::Topic(topic) => {
            bag.require_topic("pose", topic, &[POSE_STAMPED_TYPE])?;
            let what = format!("{POSE_STAMPED_TYPE} on {topic}");
            let mut out = Vec::new();
            for (e, _) in bag.entries(&[topic]) {
                let (t, pose) = bag.with_data(&e, |d| decode_pose_stamped(ser, d, &origin, &what))??;
                out.push(StampedPose::new(t, pose));
            }
            out
        }
        PoseSource::Tf { parent, child } => {
            let topics: Vec<&str> =
                TF_TOPICS.iter().copied().filter(|t| !bag.types_on(t).is_empty()).collect();
            if topics.is_empty() {
                return Err(bag.missing_topic("transform", "/tf"));
            }
            let mut dynamic = Vec::new();
            let mut fixed = Vec::new();
            for t in &topics {
                bag.require_topic("transform", t, &[TF_MESSAGE_TYPE])?;
            }
            for (e, topic) in bag.entries(&topics) {
                let what = format!("{TF_MESSAGE_TYPE} on {topic}");
                let tfs = bag.with_data(&e, |d| decode_tf_message(ser, d, &origin, &what))??;
                if topic == "/tf_static" { fixed.extend(tfs) } else { dynamic.extend(tfs) }
            }
            chain_poses(&dynamic, &fixed, parent, child).map_err(|m| DataError::format(&origin, m))?
        }
    };
    poses.sort_by(|a, b| a.timestamp.total_cmp(&b.timestamp));
    if poses.is_empty() {
        let what = match source {
            PoseSource::Topic(t) => format!("no PoseStamped message on `{t}`"),
            PoseSource::Tf { parent, child } => format!("no transform from `{parent}` to `{child}`"),
        };
        return Err(DataError::format(&origin, what));
    }
    Ok(poses)
}

/// The poses of `source` in the bag at `path`: a ROS 1 `.bag`, or a ROS 2 bag folder or file.
pub fn read_bag_poses(path: &Path, source: &PoseSource) -> Result<Vec<StampedPose>> {
    if crate::rosbag2::is_rosbag2(path) {
        read_poses(&mut crate::rosbag2::Bag2::open(path)?, source)
    } else {
        read_poses(&mut super::reader::Bag::open(path)?, source)
    }
}

/// One edge of the transform tree: static (one transform) or dynamic (stamped samples).
struct Edge {
    samples: Vec<(f64, Isometry3<f64>)>,
    fixed: bool,
}

impl Edge {
    /// parent_from_child at `t`: the static transform, or lerp + slerp between the samples
    /// around `t` (none outside their span: no extrapolation).
    fn at(&self, t: f64) -> Option<Isometry3<f64>> {
        if self.fixed {
            return self.samples.last().map(|s| s.1);
        }
        let i = self.samples.partition_point(|s| s.0 < t);
        if i < self.samples.len() && self.samples[i].0 == t {
            return Some(self.samples[i].1);
        }
        if i == 0 || i == self.samples.len() {
            return None;
        }
        let (t0, a) = self.samples[i - 1];
        let (t1, b) = self.samples[i];
        Some(a.lerp_slerp(&b, (t - t0) / (t1 - t0)))
    }
}

/// The poses of `child` in `parent` through the transform tree. The output stamps are the
/// samples of the busiest dynamic edge of the chain; the other edges are interpolated there.
pub fn chain_poses(
    dynamic: &[StampedTransform],
    fixed: &[StampedTransform],
    parent: &str,
    child: &str,
) -> std::result::Result<Vec<StampedPose>, String> {
    let mut edges: BTreeMap<(String, String), Edge> = BTreeMap::new();
    for (tfs, is_fixed) in [(fixed, true), (dynamic, false)] {
        for tf in tfs {
            let e = edges
                .entry((tf.parent.clone(), tf.child.clone()))
                .or_insert_with(|| Edge { samples: Vec::new(), fixed: is_fixed });
            e.samples.push((tf.stamp, tf.parent_from_child));
        }
    }
    for e in edges.values_mut() {
        e.samples.sort_by(|a, b| a.0.total_cmp(&b.0));
        e.samples.dedup_by(|a, b| a.0 == b.0);
    }
    let frames: BTreeSet<&str> = edges.keys().flat_map(|(p, c)| [p.as_str(), c.as_str()]).collect();
    for f in [parent, child] {
        if !frames.contains(f) {
            return Err(format!(
                "frame `{f}` is in no transform on /tf or /tf_static (frames: {})",
                frames.iter().copied().collect::<Vec<_>>().join(", ")
            ));
        }
    }
    // Breadth-first search over the undirected tree; each step remembers (from, edge, forward).
    type Step<'k> = (&'k str, &'k (String, String), bool);
    let mut adjacent: HashMap<&str, Vec<Step>> = HashMap::new();
    for k in edges.keys() {
        adjacent.entry(k.0.as_str()).or_default().push((k.1.as_str(), k, true));
        adjacent.entry(k.1.as_str()).or_default().push((k.0.as_str(), k, false));
    }
    let mut came: HashMap<&str, Step> = HashMap::new();
    let mut queue = VecDeque::from([parent]);
    while let Some(f) = queue.pop_front() {
        if f == child {
            break;
        }
        for &(next, key, forward) in adjacent.get(f).into_iter().flatten() {
            if next != parent && !came.contains_key(next) {
                came.insert(next, (f, key, forward));
                queue.push_back(next);
            }
        }
    }
    if parent != child && !came.contains_key(child) {
        return Err(format!("no chain of transforms connects `{parent}` to `{child}`"));
    }
    let mut path = Vec::new();
    let mut f = child;
    while f != parent {
        let (prev, key, forward) = came[f];
        path.push((key, forward));
        f = prev;
    }
    path.reverse();
    let busiest = path
        .iter()
        .filter(|(k, _)| !edges[*k].fixed)
        .max_by_key(|(k, _)| edges[*k].samples.len())
        .ok_or_else(|| format!("the chain `{parent}` → `{child}` is static: it has no trajectory"))?;
    let stamps: Vec<f64> = edges[busiest.0].samples.iter().map(|s| s.0).collect();
    Ok(stamps
        .into_iter()
        .filter_map(|t| {
            let mut pose = Isometry3::identity();
            for (k, forward) in &path {
                let step = edges[*k].at(t)?;
                pose *= if *forward { step } else { step.inverse() };
            }
            Some(StampedPose::new(t, pose))
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    fn tf(stamp: f64, parent: &str, child: &str, x: f64, yaw: f64) -> StampedTransform {
        StampedTransform {
            stamp,
            parent: parent.into(),
            child: child.into(),
            parent_from_child: Isometry3::new(Vector3::new(x, 0.0, 0.0), Vector3::new(0.0, 0.0, yaw)),
        }
    }

    #[test]
    fn chains_compose_invert_and_interpolate() {
        // world → odom (slow), odom → base (fast), base → camera (static), and a branch
        // world ← marker traversed backwards.
        let dynamic = vec![
            tf(0.0, "world", "odom", 0.0, 0.0),
            tf(1.0, "world", "odom", 1.0, 0.0),
            tf(0.0, "odom", "base", 0.0, 0.0),
            tf(0.25, "odom", "base", 0.5, 0.0),
            tf(0.5, "odom", "base", 1.0, 0.0),
            tf(2.0, "odom", "base", 2.0, 0.0),
        ];
        let fixed = vec![
            tf(0.0, "base", "camera", 0.1, std::f64::consts::FRAC_PI_2),
            tf(0.0, "marker", "world", 3.0, 0.0),
        ];
        let p = chain_poses(&dynamic, &fixed, "world", "camera").unwrap();
        // Stamps of odom → base (the busiest); 2.0 lies outside world → odom and is dropped.
        assert_eq!(p.iter().map(|s| s.timestamp).collect::<Vec<_>>(), vec![0.0, 0.25, 0.5]);
        // t = 0.5: world→odom interpolated to x 0.5, odom→base x 1.0, camera 0.1 further.
        assert!((p[2].world_from_camera.translation.vector.x - 1.6).abs() < 1e-12);
        let yaw = p[2].world_from_camera.rotation.euler_angles().2;
        assert!((yaw - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        let q = chain_poses(&dynamic, &fixed, "marker", "camera").unwrap();
        assert!((q[2].world_from_camera.translation.vector.x - 4.6).abs() < 1e-12);
        let back = chain_poses(&dynamic, &fixed, "camera", "world").unwrap();
        let round = back[2].world_from_camera * p[2].world_from_camera;
        assert!(round.translation.vector.norm() < 1e-12 && round.rotation.angle() < 1e-12);
        let e = chain_poses(&dynamic, &fixed, "world", "lidar").unwrap_err();
        assert!(e.contains("`lidar`") && e.contains("frames: base, camera"), "{e}");
        let e = chain_poses(&dynamic, &fixed, "base", "camera").unwrap_err();
        assert!(e.contains("static"), "{e}");
        let island = vec![tf(0.0, "a", "b", 0.0, 0.0)];
        let e = chain_poses(&dynamic, &island, "world", "b").unwrap_err();
        assert!(e.contains("no chain"), "{e}");
        assert!(PoseSource::tf("world").is_err());
        assert_eq!(
            PoseSource::tf("/world:/kinect").unwrap(),
            PoseSource::Tf { parent: "world".into(), child: "kinect".into() }
        );
    }
}
