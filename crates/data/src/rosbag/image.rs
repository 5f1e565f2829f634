//! `sensor_msgs/Image` and `sensor_msgs/CompressedImage` decoding (docs/datasets.md).
//!
//! Image: Header, u32 height, u32 width, string encoding, u8 is_bigendian, u32 step, uint8[]
//! data. Rows are `step` bytes apart (padding is skipped) and multi-byte samples follow
//! `is_bigendian`. Depth units follow REP 118: `16UC1` is millimetres, `32FC1` metres with NaN
//! for no return.
//!
//! CompressedImage: Header, string format, uint8[] data. `format` is legacy `jpeg`/`png`, or
//! compressed_image_transport's `"<enc>; jpeg compressed <enc2>"`, or
//! compressed_depth_image_transport's `"<enc>; compressedDepth[ png]"`, whose data is a 12-byte
//! ConfigHeader (i32 format, f32 depthQuantA, f32 depthQuantB) then a 16-bit PNG: for `16UC1`
//! the raw millimetres, for `32FC1` quantised inverse depth `v`, decoded as
//! `depth = depthQuantA / (v - depthQuantB)` and NaN where `v == 0`.
//! That formula, the encoder's `A = z0 (z0 + 1)`, `B = 1 - A / depth_max`, `v = A / d + B`
//! truncated, and the header layout were checked against compressed_depth_image_transport's
//! `codec.cpp` (ros-perception/image_transport_plugins, noetic): the fixture bag's
//! `/compressed_depth_m` topic is written by `scripts/make_bag_fixtures.py` with exactly that
//! encoder in float32 and the decoded depths are compared bit for bit. No bag recorded by the
//! real ROS node was available offline to check against. The `rvl` variant (u32 width, u32
//! height, then an RVL stream of the same values) is decoded by [`super::rvl`], checked the
//! same way against the script's RVL encoder.

use std::path::Path;

use image::{DynamicImage, RgbImage, RgbaImage};

use crate::error::{DataError, Result};
use crate::image_io::{Depth16, Gray8, decode};

use super::cdr::CdrReader;
use super::reader::BagMessage;
use super::ros1::{Ros1Reader, RosHeader, check_md5};
use super::wire::Wire;

pub const IMAGE_TYPE: &str = "sensor_msgs/Image";
pub const COMPRESSED_IMAGE_TYPE: &str = "sensor_msgs/CompressedImage";

/// Decoded pixels, in the units of the source.
#[derive(Debug, Clone, PartialEq)]
pub enum Pixels {
    /// `rgb8`, `bgr8` (reordered to RGB), and colour JPEG/PNG.
    Rgb8(RgbImage),
    /// `rgba8`, `bgra8` (reordered to RGBA).
    Rgba8(RgbaImage),
    Mono8(Gray8),
    /// `mono16`: 16-bit intensity.
    Mono16(Depth16),
    /// `16UC1`: depth in millimetres, 0 = no return.
    DepthMm(Depth16),
    /// `32FC1`: depth in metres, NaN = no return (row-major, `width * height` values).
    DepthM(Vec<f32>),
}

/// One decoded image message.
#[derive(Debug, Clone, PartialEq)]
pub struct RosImage {
    pub header: RosHeader,
    pub width: u32,
    pub height: u32,
    /// The ROS encoding (`rgb8`, `16UC1`…) or, for compressed images, the `format` string.
    pub encoding: String,
    pub pixels: Pixels,
}

impl RosImage {
    /// The image as 8-bit RGB: colour images lose alpha, `mono8` is replicated; depth and
    /// 16-bit images are an error.
    pub fn to_rgb(&self, origin: &Path) -> Result<RgbImage> {
        match &self.pixels {
            Pixels::Rgb8(i) => Ok(i.clone()),
            Pixels::Rgba8(i) => Ok(DynamicImage::ImageRgba8(i.clone()).to_rgb8()),
            Pixels::Mono8(i) => Ok(DynamicImage::ImageLuma8(i.clone()).to_rgb8()),
            _ => Err(DataError::image(
                origin,
                format!("expected a colour image, found encoding `{}`", self.encoding),
            )),
        }
    }

    /// Depth in metres with 0.0 where invalid (NaN, ±inf, 0, negative), as `RgbdFrame` wants.
    /// `16UC1` and `mono16` are millimetres (REP 118), `32FC1` metres.
    pub fn to_depth_m(&self, origin: &Path) -> Result<Vec<f32>> {
        let clean = |d: f32| if d.is_finite() && d > 0.0 { d } else { 0.0 };
        match &self.pixels {
            Pixels::DepthMm(i) | Pixels::Mono16(i) => {
                Ok(i.as_raw().iter().map(|&v| v as f32 / 1000.0).collect())
            }
            Pixels::DepthM(d) => Ok(d.iter().map(|&v| clean(v)).collect()),
            _ => Err(DataError::image(
                origin,
                format!("expected a depth image (16UC1 or 32FC1), found `{}`", self.encoding),
            )),
        }
    }

    /// Depth units per metre of this image's raw values (`Camera::depth_scale`): 1000 for
    /// millimetres, 1 for float metres.
    pub fn depth_scale(&self) -> Option<f64> {
        match self.pixels {
            Pixels::DepthMm(_) | Pixels::Mono16(_) => Some(1000.0),
            Pixels::DepthM(_) => Some(1.0),
            _ => None,
        }
    }
}

/// Decodes an Image or CompressedImage message by its connection type.
pub fn decode_message(msg: &BagMessage, origin: &Path) -> Result<RosImage> {
    check_md5(&msg.connection, origin)?;
    let what = format!("{} on {}", msg.connection.msg_type, msg.connection.topic);
    match msg.connection.msg_type.as_str() {
        IMAGE_TYPE => decode_image(&msg.data, origin, &what),
        COMPRESSED_IMAGE_TYPE => decode_compressed(&msg.data, origin, &what),
        other => Err(DataError::format(
            origin,
            format!(
                "topic {} carries {other}, not sensor_msgs/Image or sensor_msgs/CompressedImage",
                msg.connection.topic
            ),
        )),
    }
}

/// Bytes per pixel of the raw encodings matmap reads.
fn bytes_per_pixel(encoding: &str) -> Option<usize> {
    Some(match encoding {
        "rgb8" | "bgr8" => 3,
        "rgba8" | "bgra8" => 4,
        "mono8" | "8UC1" => 1,
        "mono16" | "16UC1" => 2,
        "32FC1" => 4,
        _ => return None,
    })
}

/// Decodes a ROS 1 `sensor_msgs/Image`; `what` names the message in errors.
pub fn decode_image(data: &[u8], origin: &Path, what: &str) -> Result<RosImage> {
    image_from(&mut Ros1Reader::new(data, origin, what))
}

/// Decodes a ROS 2 (CDR) `sensor_msgs/msg/Image`.
pub fn decode_image_cdr(data: &[u8], origin: &Path, what: &str) -> Result<RosImage> {
    image_from(&mut CdrReader::new(data, origin, what)?)
}

fn image_from<'a>(r: &mut impl Wire<'a>) -> Result<RosImage> {
    let header = r.header()?;
    let height = r.u32("height")?;
    let width = r.u32("width")?;
    let encoding = r.string("encoding")?;
    let big = r.u8("is_bigendian")? != 0;
    let step = r.u32("step")? as u64;
    let bytes = r.byte_array("data")?;
    let bpp = bytes_per_pixel(&encoding).ok_or_else(|| {
        r.err(format!(
            "unsupported image encoding `{encoding}` (expected rgb8, bgr8, rgba8, bgra8, mono8, mono16, 16UC1 or 32FC1)"
        ))
    })?;
    if width == 0 || height == 0 {
        return Err(r.err(format!("empty image ({width}x{height})")));
    }
    let row = width as u64 * bpp as u64;
    if step < row {
        return Err(
            r.err(format!("step {step} is shorter than a row of {width} {encoding} pixels ({row} bytes)"))
        );
    }
    let need = step.checked_mul(height as u64 - 1).and_then(|n| n.checked_add(row)).unwrap_or(u64::MAX);
    if (bytes.len() as u64) < need {
        return Err(r.err(format!(
            "{width}x{height} {encoding} image with step {step} needs {need} bytes of data, message has {}",
            bytes.len()
        )));
    }
    // Every row is in bounds now, and the output is never larger than the data.
    let (step, row) = (step as usize, row as usize);
    let mut packed = Vec::with_capacity(row * height as usize);
    for y in 0..height as usize {
        packed.extend_from_slice(&bytes[y * step..y * step + row]);
    }
    let u16s = || -> Vec<u16> {
        packed
            .chunks_exact(2)
            .map(|c| if big { u16::from_be_bytes([c[0], c[1]]) } else { u16::from_le_bytes([c[0], c[1]]) })
            .collect()
    };
    let img16 = |v: Vec<u16>| Depth16::from_raw(width, height, v).expect("sized from width and height");
    let pixels = match encoding.as_str() {
        "rgb8" => Pixels::Rgb8(RgbImage::from_raw(width, height, packed).expect("sized")),
        "bgr8" => {
            let mut p = packed;
            p.chunks_exact_mut(3).for_each(|c| c.swap(0, 2));
            Pixels::Rgb8(RgbImage::from_raw(width, height, p).expect("sized"))
        }
        "rgba8" => Pixels::Rgba8(RgbaImage::from_raw(width, height, packed).expect("sized")),
        "bgra8" => {
            let mut p = packed;
            p.chunks_exact_mut(4).for_each(|c| c.swap(0, 2));
            Pixels::Rgba8(RgbaImage::from_raw(width, height, p).expect("sized"))
        }
        "mono8" | "8UC1" => Pixels::Mono8(Gray8::from_raw(width, height, packed).expect("sized")),
        "mono16" => Pixels::Mono16(img16(u16s())),
        "16UC1" => Pixels::DepthMm(img16(u16s())),
        _ => Pixels::DepthM(
            packed
                .chunks_exact(4)
                .map(|c| {
                    let b = [c[0], c[1], c[2], c[3]];
                    if big { f32::from_be_bytes(b) } else { f32::from_le_bytes(b) }
                })
                .collect(),
        ),
    };
    Ok(RosImage { header, width, height, encoding, pixels })
}

/// RVL payload of compressedDepth: u32 width, u32 height, then the RVL stream.
fn rvl_image(data: &[u8]) -> std::result::Result<Depth16, String> {
    if data.len() < 8 {
        return Err(format!("{} bytes, too short for its width and height", data.len()));
    }
    let width = u32::from_le_bytes([data[0], data[1], data[2], data[3]]);
    let height = u32::from_le_bytes([data[4], data[5], data[6], data[7]]);
    let count = width as u64 * height as u64;
    if width == 0 || height == 0 {
        return Err(format!("empty image ({width}x{height})"));
    }
    // One nibble can stand for a whole run of zeros, so the stream length does not bound the
    // image size; 2^25 pixels (64 MiB, four 4K frames) does.
    if count > 1 << 25 {
        return Err(format!("{width}x{height} is implausibly large"));
    }
    let px = super::rvl::decode(&data[8..], count as usize)?;
    Ok(Depth16::from_raw(width, height, px).expect("decode returns width*height pixels"))
}

/// Decodes a ROS 1 `sensor_msgs/CompressedImage` (JPEG, PNG, or compressedDepth PNG or RVL).
pub fn decode_compressed(data: &[u8], origin: &Path, what: &str) -> Result<RosImage> {
    compressed_from(&mut Ros1Reader::new(data, origin, what), origin, what)
}

/// Decodes a ROS 2 (CDR) `sensor_msgs/msg/CompressedImage`.
pub fn decode_compressed_cdr(data: &[u8], origin: &Path, what: &str) -> Result<RosImage> {
    compressed_from(&mut CdrReader::new(data, origin, what)?, origin, what)
}

fn compressed_from<'a>(r: &mut impl Wire<'a>, origin: &Path, what: &str) -> Result<RosImage> {
    let header = r.header()?;
    let format = r.string("format")?;
    let bytes = r.byte_array("data")?;
    let (encoding, rest) = match format.split_once(';') {
        Some((e, rest)) => (e.trim(), rest.trim()),
        None => (format.trim(), ""),
    };
    let err = |m: String| DataError::image(origin, format!("{what}: {m}"));
    if rest.starts_with("compressedDepth") || encoding == "compressedDepth" {
        let codec = rest.strip_prefix("compressedDepth").unwrap_or("").trim();
        if bytes.len() <= 12 {
            return Err(err(format!(
                "compressedDepth data of {} bytes has no room for its 12-byte header and image",
                bytes.len()
            )));
        }
        let quant_a = f32::from_le_bytes([bytes[4], bytes[5], bytes[6], bytes[7]]);
        let quant_b = f32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]);
        let v = match codec {
            "" | "png" => {
                let png =
                    decode(&bytes[12..], origin).map_err(|e| err(format!("compressedDepth PNG: {e}")))?;
                let DynamicImage::ImageLuma16(v) = png else {
                    return Err(err(format!(
                        "compressedDepth PNG is {:?}, expected 16-bit grey",
                        png.color()
                    )));
                };
                v
            }
            "rvl" => rvl_image(&bytes[12..]).map_err(|m| err(format!("compressedDepth RVL: {m}")))?,
            other => {
                return Err(err(format!("compressedDepth codec `{other}` is not supported (png or rvl)")));
            }
        };
        let (width, height) = v.dimensions();
        let pixels = match encoding {
            "16UC1" | "mono16" => Pixels::DepthMm(v),
            "32FC1" => Pixels::DepthM(
                v.as_raw()
                    .iter()
                    .map(|&q| if q == 0 { f32::NAN } else { quant_a / (q as f32 - quant_b) })
                    .collect(),
            ),
            other => {
                return Err(err(format!("compressedDepth of encoding `{other}` (expected 16UC1 or 32FC1)")));
            }
        };
        return Ok(RosImage { header, width, height, encoding: format.clone(), pixels });
    }
    let img = decode(bytes, origin).map_err(|e| err(format!("{format}: {e}")))?;
    let (width, height) = (img.width(), img.height());
    let pixels = match img {
        DynamicImage::ImageRgb8(i) => Pixels::Rgb8(i),
        DynamicImage::ImageRgba8(i) => Pixels::Rgba8(i),
        DynamicImage::ImageLuma8(i) => Pixels::Mono8(i),
        DynamicImage::ImageLuma16(i) if encoding == "16UC1" => Pixels::DepthMm(i),
        DynamicImage::ImageLuma16(i) => Pixels::Mono16(i),
        DynamicImage::ImageLumaA8(_) => Pixels::Rgba8(img.to_rgba8()),
        other => {
            return Err(err(format!("compressed image of colour type {:?} is not supported", other.color())));
        }
    };
    Ok(RosImage { header, width, height, encoding: format.clone(), pixels })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Serializes a `sensor_msgs/Image` by hand, following the ROS1 layout.
    fn image_msg(h: u32, w: u32, enc: &str, big: bool, step: u32, data: &[u8]) -> Vec<u8> {
        let mut m = vec![0, 0, 0, 0];
        m.extend_from_slice(&1311868164u32.to_le_bytes());
        m.extend_from_slice(&5000u32.to_le_bytes());
        m.extend_from_slice(&3u32.to_le_bytes());
        m.extend_from_slice(b"cam");
        m.extend_from_slice(&h.to_le_bytes());
        m.extend_from_slice(&w.to_le_bytes());
        m.extend_from_slice(&(enc.len() as u32).to_le_bytes());
        m.extend_from_slice(enc.as_bytes());
        m.push(big as u8);
        m.extend_from_slice(&step.to_le_bytes());
        m.extend_from_slice(&(data.len() as u32).to_le_bytes());
        m.extend_from_slice(data);
        m
    }

    #[test]
    fn research_test_vector_16uc1() {
        // 4x6 16UC1, values 500, 600, …, 2800: 93 bytes.
        let vals: Vec<u16> = (0..24).map(|i| 500 + 100 * i).collect();
        let data: Vec<u8> = vals.iter().flat_map(|v| v.to_le_bytes()).collect();
        let m = image_msg(4, 6, "16UC1", false, 12, &data);
        assert_eq!(m.len(), 93);
        assert_eq!(&m[..12], &[0, 0, 0, 0, 0x04, 0x85, 0x31, 0x4e, 0x88, 0x13, 0, 0]);
        let img = decode_image(&m, Path::new("v.bag"), "Image on /d").unwrap();
        assert_eq!(img.header.frame_id, "cam");
        assert_eq!((img.width, img.height), (6, 4));
        let Pixels::DepthMm(d) = &img.pixels else { panic!("16UC1 is millimetres") };
        assert_eq!(d.as_raw(), &vals);
        assert_eq!(img.to_depth_m(Path::new("v.bag")).unwrap()[1], 0.6);
        assert_eq!(img.depth_scale(), Some(1000.0));
        assert!(img.to_rgb(Path::new("v.bag")).is_err());
    }

    #[test]
    fn bad_images_are_errors_naming_bag_and_topic() {
        let o = Path::new("e.bag");
        let cases = [
            (image_msg(2, 2, "rgb8", false, 5, &[0; 12]), "step 5 is shorter"),
            (image_msg(2, 2, "rgb8", false, 6, &[0; 11]), "needs 12 bytes"),
            (image_msg(2, 2, "yuv422", false, 4, &[0; 8]), "unsupported image encoding `yuv422`"),
            (image_msg(0, 2, "mono8", false, 2, &[]), "empty image"),
            (image_msg(1, 1, "mono8", false, 1, &[])[..40].to_vec(), "cut short"),
        ];
        for (m, want) in cases {
            let e = decode_image(&m, o, "sensor_msgs/Image on /cam").unwrap_err().to_string();
            assert!(e.starts_with("e.bag: ") && e.contains("/cam") && e.contains(want), "{e}");
        }
        // A huge `step` or size cannot overflow or allocate: it is checked against the data.
        let e = decode_image(&image_msg(u32::MAX, u32::MAX, "mono8", false, u32::MAX, &[0; 4]), o, "x")
            .unwrap_err()
            .to_string();
        assert!(e.contains("needs"), "{e}");
    }

    fn compressed_msg(format: &str, data: &[u8]) -> Vec<u8> {
        let mut m = vec![0u8; 12];
        m.extend_from_slice(&0u32.to_le_bytes());
        m.extend_from_slice(&(format.len() as u32).to_le_bytes());
        m.extend_from_slice(format.as_bytes());
        m.extend_from_slice(&(data.len() as u32).to_le_bytes());
        m.extend_from_slice(data);
        m
    }

    #[test]
    fn bad_compressed_images_are_errors() {
        let o = Path::new("c.bag");
        let cases = [
            (compressed_msg("32FC1; compressedDepth zstd", &[0; 40]), "`zstd` is not supported"),
            (compressed_msg("16UC1; compressedDepth rvl", &[0; 16]), "too short"),
            (compressed_msg("16UC1; compressedDepth rvl", &[0; 20]), "empty image"),
            (compressed_msg("16UC1; compressedDepth", &[0; 12]), "12-byte header"),
            (compressed_msg("16UC1; compressedDepth png", &[0; 30]), "compressedDepth PNG"),
            (compressed_msg("jpeg", b"not a jpeg at all"), "jpeg"),
        ];
        for (m, want) in cases {
            let e = decode_compressed(&m, o, "CompressedImage on /z").unwrap_err().to_string();
            assert!(e.contains("c.bag") && e.contains("/z") && e.contains(want), "{e}");
        }
    }
}
