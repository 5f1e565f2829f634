//! TUM RGB-D sequence folders (Sturm et al., IROS 2012; docs/datasets.md): `rgb.txt`, `depth.txt`,
//! optional `groundtruth.txt`, `rgb/*.png` (8-bit colour) and `depth/*.png` (16-bit, 5000 = 1 m,
//! 0 = no depth), read exactly as TUM's tools read them, plus a writer for the same layout that
//! the synthetic world and the tests use.
//!
//! - [`TumIndex`]: the lists, their association (`associate.py`: greedy by time difference,
//!   below 0.02 s by default) and the ground truth; no image is decoded.
//! - [`TumSequence`]: an index plus the camera; an [`RgbdSource`](crate::RgbdSource) decoding one
//!   frame at a time.
//! - [`resolve_camera`]: `--camera` file, else `camera.json`, else `freiburg1/2/3` in the folder
//!   name (ORB-SLAM2's TUM1/2/3 values, `configs/cameras/`), else an error saying to pass `--camera`.
//! - [`TumWriter`]: writes a folder of frames with its lists, `camera.json` and ground truth.
//! - [`inspect_tum`]: the `tum` arm of `matmap data inspect`.

mod camera;
mod index;
mod inspect;
mod sequence;
mod writer;

pub use camera::{CameraSource, DepthFactor, freiburg_camera, resolve_camera};
pub use index::{FramePair, ListItem, TumIndex};
pub use inspect::{INSPECT_SAMPLE_FRAMES, inspect_tum};
pub use sequence::{TumOptions, TumSequence};
pub use writer::TumWriter;
