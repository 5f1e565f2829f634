//! `sensor_msgs/CameraInfo`: Header, u32 height, u32 width, string distortion_model,
//! float64[] D, float64[9] K, float64[9] R, float64[12] P, u32 binning_x, u32 binning_y,
//! RegionOfInterest roi (u32 x_offset, y_offset, height, width; bool do_rectify).

use std::path::Path;

use crate::error::Result;
use crate::frame::Camera;

use super::cdr::CdrReader;
use super::ros1::{Ros1Reader, RosHeader};
use super::wire::Wire;

pub const CAMERA_INFO_TYPE: &str = "sensor_msgs/CameraInfo";

#[derive(Debug, Clone, PartialEq)]
pub struct CameraInfo {
    pub header: RosHeader,
    pub width: u32,
    pub height: u32,
    pub distortion_model: String,
    pub d: Vec<f64>,
    /// Row-major 3×3 intrinsics `[fx 0 cx; 0 fy cy; 0 0 1]`.
    pub k: [f64; 9],
    pub r: [f64; 9],
    pub p: [f64; 12],
    pub binning_x: u32,
    pub binning_y: u32,
}

impl CameraInfo {
    /// Decodes a ROS 1 message.
    pub fn decode(data: &[u8], origin: &Path, what: &str) -> Result<CameraInfo> {
        Self::decode_from(&mut Ros1Reader::new(data, origin, what))
    }

    /// Decodes a ROS 2 (CDR) `sensor_msgs/msg/CameraInfo` (the same fields, lower-case `d`,
    /// `k`, `r`, `p`).
    pub fn decode_cdr(data: &[u8], origin: &Path, what: &str) -> Result<CameraInfo> {
        Self::decode_from(&mut CdrReader::new(data, origin, what)?)
    }

    fn decode_from<'a>(r: &mut impl Wire<'a>) -> Result<CameraInfo> {
        let info = CameraInfo {
            header: r.header()?,
            height: r.u32("height")?,
            width: r.u32("width")?,
            distortion_model: r.string("distortion_model")?,
            d: r.f64_array("D")?,
            k: r.f64_fixed("K")?,
            r: r.f64_fixed("R")?,
            p: r.f64_fixed("P")?,
            binning_x: r.u32("binning_x")?,
            binning_y: r.u32("binning_y")?,
        };
        for f in ["roi.x_offset", "roi.y_offset", "roi.height", "roi.width"] {
            r.u32(f)?;
        }
        r.u8("roi.do_rectify")?;
        Ok(info)
    }

    /// The pinhole camera of `K`. `depth_scale` is the depth image's units per metre (1000 for
    /// `16UC1` millimetres, 1 for `32FC1` metres). Uncalibrated infos (K all zero) are an error.
    pub fn to_camera(&self, depth_scale: f64, origin: &Path) -> Result<Camera> {
        let cam = Camera {
            fx: self.k[0],
            fy: self.k[4],
            cx: self.k[2],
            cy: self.k[5],
            width: self.width,
            height: self.height,
            depth_scale,
        };
        cam.validate(origin)?;
        Ok(cam)
    }
}
