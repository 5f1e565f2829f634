//! ROS1 bag v2.0 of a written synthetic sequence (docs/datasets.md), with the topics of
//! the TUM RGB-D bags: `/camera/rgb/image_color` (sensor_msgs/Image rgb8),
//! `/camera/depth/image` (Image 32FC1, metres, NaN = no return) and `/camera/rgb/camera_info`,
//! so that the mapper's bag path runs on data with exact ground truth.
//!
//! Layout: magic, a BAG_HEADER record padded to 4096 bytes, one CHUNK per frame (connection
//! records in the first, then the frame's three MESSAGE_DATA records) each followed by one
//! INDEX_DATA record per connection, then the CONNECTION and CHUNK_INFO records at `index_pos`.
//! The file is written to a temporary name and renamed, so a killed run leaves no partial bag.

use std::fs::File;
use std::io::{BufWriter, Seek, SeekFrom, Write};
use std::path::Path;

use matmap_data::error::{DataError, Result};
use matmap_data::frame::Camera;
use matmap_data::image_io::{read_depth16, read_rgb};
use matmap_data::tum_text::read_list;

/// Chunk compression written.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BagCompression {
    None,
    Lz4,
    Bz2,
}

impl BagCompression {
    pub fn parse(s: &str) -> std::result::Result<BagCompression, String> {
        match s {
            "none" => Ok(BagCompression::None),
            "lz4" => Ok(BagCompression::Lz4),
            "bz2" => Ok(BagCompression::Bz2),
            other => Err(format!("unknown bag compression `{other}` (none, lz4, bz2)")),
        }
    }
    fn name(self) -> &'static str {
        match self {
            BagCompression::None => "none",
            BagCompression::Lz4 => "lz4",
            BagCompression::Bz2 => "bz2",
        }
    }
}

const HEADER_DEF: &str = "uint32 seq\ntime stamp\nstring frame_id\n";
const IMAGE_DEF: &str = "std_msgs/Header header\nuint32 height\nuint32 width\nstring encoding\nuint8 is_bigendian\nuint32 step\nuint8[] data\n";
const CAMERA_INFO_DEF: &str = "std_msgs/Header header\nuint32 height\nuint32 width\nstring distortion_model\nfloat64[] D\nfloat64[9] K\nfloat64[9] R\nfloat64[12] P\nuint32 binning_x\nuint32 binning_y\nsensor_msgs/RegionOfInterest roi\n";
const ROI_DEF: &str = "uint32 x_offset\nuint32 y_offset\nuint32 height\nuint32 width\nbool do_rectify\n";

/// (topic, type, md5, definition) of the three connections, in id order.
fn connections() -> [(&'static str, &'static str, &'static str, String); 3] {
    let sep = "================================================================================\n";
    let image = format!("{IMAGE_DEF}\n{sep}MSG: std_msgs/Header\n{HEADER_DEF}");
    let info = format!(
        "{CAMERA_INFO_DEF}\n{sep}MSG: std_msgs/Header\n{HEADER_DEF}\n{sep}MSG: sensor_msgs/RegionOfInterest\n{ROI_DEF}"
    );
    [
        ("/camera/rgb/image_color", "sensor_msgs/Image", "060021388200f6f0f447d0fcd9c64743", image.clone()),
        ("/camera/depth/image", "sensor_msgs/Image", "060021388200f6f0f447d0fcd9c64743", image),
        ("/camera/rgb/camera_info", "sensor_msgs/CameraInfo", "c9a58c1b0b154e0e6da7578cb991d214", info),
    ]
}

/// A header field `<u32 len><name>=<value>`.
fn field(out: &mut Vec<u8>, name: &str, value: &[u8]) {
    out.extend_from_slice(&((name.len() + 1 + value.len()) as u32).to_le_bytes());
    out.extend_from_slice(name.as_bytes());
    out.push(b'=');
    out.extend_from_slice(value);
}

/// A record `<u32 header_len><header><u32 data_len><data>`.
fn record(out: &mut Vec<u8>, header: &[u8], data: &[u8]) {
    out.extend_from_slice(&(header.len() as u32).to_le_bytes());
    out.extend_from_slice(header);
    out.extend_from_slice(&(data.len() as u32).to_le_bytes());
    out.extend_from_slice(data);
}

/// ROS time of a timestamp in seconds: (sec, nsec), at the microsecond precision of TUM stamps
/// (an f64 near 1.3e9 s resolves only about 0.24 µs, so finer digits would be noise).
pub fn ros_time(t: f64) -> (u32, u32) {
    let sec = t.floor();
    let ns = ((t - sec) * 1e6).round() as u32 * 1000;
    if ns >= 1_000_000_000 { (sec as u32 + 1, ns - 1_000_000_000) } else { (sec as u32, ns) }
}

fn time_bytes(t: (u32, u32)) -> [u8; 8] {
    let mut b = [0u8; 8];
    b[..4].copy_from_slice(&t.0.to_le_bytes());
    b[4..].copy_from_slice(&t.1.to_le_bytes());
    b
}

fn ros_string(out: &mut Vec<u8>, s: &str) {
    out.extend_from_slice(&(s.len() as u32).to_le_bytes());
    out.extend_from_slice(s.as_bytes());
}

/// A std_msgs/Header: sequence number, stamp (sec, nsec) and frame id.
#[derive(Debug, Clone, Copy)]
pub struct MsgHeader<'a> {
    pub seq: u32,
    pub stamp: (u32, u32),
    pub frame_id: &'a str,
}

fn ros_header(out: &mut Vec<u8>, h: &MsgHeader) {
    out.extend_from_slice(&h.seq.to_le_bytes());
    out.extend_from_slice(&time_bytes(h.stamp));
    ros_string(out, h.frame_id);
}

/// Serialises a sensor_msgs/Image.
pub fn image_msg(header: &MsgHeader, w: u32, h: u32, encoding: &str, step: u32, data: &[u8]) -> Vec<u8> {
    let mut m = Vec::with_capacity(data.len() + 64);
    ros_header(&mut m, header);
    m.extend_from_slice(&h.to_le_bytes());
    m.extend_from_slice(&w.to_le_bytes());
    ros_string(&mut m, encoding);
    m.push(0);
    m.extend_from_slice(&step.to_le_bytes());
    m.extend_from_slice(&(data.len() as u32).to_le_bytes());
    m.extend_from_slice(data);
    m
}

/// Serialises a sensor_msgs/CameraInfo of a distortion-free pinhole camera.
pub fn camera_info_msg(header: &MsgHeader, cam: &Camera) -> Vec<u8> {
    let mut m = Vec::new();
    ros_header(&mut m, header);
    m.extend_from_slice(&cam.height.to_le_bytes());
    m.extend_from_slice(&cam.width.to_le_bytes());
    ros_string(&mut m, "plumb_bob");
    m.extend_from_slice(&5u32.to_le_bytes());
    let k = [cam.fx, 0.0, cam.cx, 0.0, cam.fy, cam.cy, 0.0, 0.0, 1.0];
    let r = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0];
    let p = [cam.fx, 0.0, cam.cx, 0.0, 0.0, cam.fy, cam.cy, 0.0, 0.0, 0.0, 1.0, 0.0];
    for v in [0.0f64; 5].iter().chain(&k).chain(&r).chain(&p) {
        m.extend_from_slice(&v.to_le_bytes());
    }
    for v in [0u32, 0, 0, 0, 0, 0] {
        m.extend_from_slice(&v.to_le_bytes());
    }
    m.push(0);
    m
}

fn compress(kind: BagCompression, data: &[u8], origin: &Path) -> Result<Vec<u8>> {
    let err = |e: std::io::Error| DataError::io(origin, e);
    Ok(match kind {
        BagCompression::None => data.to_vec(),
        BagCompression::Lz4 => {
            let mut enc = lz4_flex::frame::FrameEncoder::new(Vec::new());
            enc.write_all(data).map_err(err)?;
            enc.finish().map_err(|e| DataError::format(origin, e.to_string()))?
        }
        BagCompression::Bz2 => {
            let mut enc = bzip2::write::BzEncoder::new(Vec::new(), bzip2::Compression::best());
            enc.write_all(data).map_err(err)?;
            enc.finish().map_err(err)?
        }
    })
}

fn connection_record(out: &mut Vec<u8>, id: u32, c: &(&str, &str, &str, String)) {
    let mut h = Vec::new();
    field(&mut h, "op", &[0x07]);
    field(&mut h, "conn", &id.to_le_bytes());
    field(&mut h, "topic", c.0.as_bytes());
    let mut d = Vec::new();
    field(&mut d, "topic", c.0.as_bytes());
    field(&mut d, "type", c.1.as_bytes());
    field(&mut d, "md5sum", c.2.as_bytes());
    field(&mut d, "message_definition", c.3.as_bytes());
    field(&mut d, "callerid", b"/matmap_synth");
    field(&mut d, "latching", b"0");
    record(out, &h, &d);
}

fn bag_header(index_pos: u64, conns: u32, chunks: u32) -> Vec<u8> {
    let mut h = Vec::new();
    field(&mut h, "op", &[0x03]);
    field(&mut h, "index_pos", &index_pos.to_le_bytes());
    field(&mut h, "conn_count", &conns.to_le_bytes());
    field(&mut h, "chunk_count", &chunks.to_le_bytes());
    let pad = 4096 - 8 - h.len();
    let mut out = Vec::with_capacity(4096);
    record(&mut out, &h, &vec![b' '; pad]);
    out
}

/// Writes `bag` from the TUM sequence folder `seq` (rgb.txt, depth.txt, camera.json).
/// Returns the number of frames.
pub fn write_bag(seq: &Path, bag: &Path, compression: BagCompression) -> Result<usize> {
    let cam = Camera::load(&seq.join("camera.json"))?;
    let rgb = read_list(&seq.join("rgb.txt"))?;
    let depth = read_list(&seq.join("depth.txt"))?;
    if rgb.len() != depth.len() {
        return Err(DataError::format(
            seq,
            format!("rgb.txt lists {} frames, depth.txt {}", rgb.len(), depth.len()),
        ));
    }
    let conns = connections();
    let tmp = bag.with_extension("bag.tmp");
    let file = File::create(&tmp).map_err(|e| DataError::io(&tmp, e))?;
    let mut w = BufWriter::new(file);
    let io = |e: std::io::Error| DataError::io(&tmp, e);
    w.write_all(b"#ROSBAG V2.0\n").map_err(io)?;
    w.write_all(&bag_header(0, 0, 0)).map_err(io)?;
    let mut pos: u64 = 13 + 4096;
    let mut chunk_infos = Vec::new();
    for (k, (re, de)) in rgb.iter().zip(&depth).enumerate() {
        let file_of = |e: &matmap_data::tum_text::ListEntry| {
            seq.join(e.fields.first().map(String::as_str).unwrap_or(""))
        };
        let im = read_rgb(&file_of(re))?;
        let d16 = read_depth16(&file_of(de))?;
        if im.dimensions() != d16.dimensions() {
            return Err(DataError::format(file_of(de), "depth and RGB sizes differ"));
        }
        let (t_rgb, t_d) = (ros_time(re.timestamp), ros_time(de.timestamp));
        let depth_m: Vec<u8> = d16
            .pixels()
            .flat_map(|p| {
                (if p[0] == 0 { f32::NAN } else { (p[0] as f64 / cam.depth_scale) as f32 }).to_le_bytes()
            })
            .collect();
        const FRAME: &str = "/openni_rgb_optical_frame";
        let h_rgb = MsgHeader { seq: k as u32, stamp: t_rgb, frame_id: FRAME };
        let h_d = MsgHeader { seq: k as u32, stamp: t_d, frame_id: FRAME };
        let msgs = [
            (0u32, t_rgb, image_msg(&h_rgb, cam.width, cam.height, "rgb8", 3 * cam.width, im.as_raw())),
            (1, t_d, image_msg(&h_d, cam.width, cam.height, "32FC1", 4 * cam.width, &depth_m)),
            (2, t_rgb, camera_info_msg(&h_rgb, &cam)),
        ];
        let mut chunk = Vec::new();
        if k == 0 {
            for (id, c) in conns.iter().enumerate() {
                connection_record(&mut chunk, id as u32, c);
            }
        }
        let mut offsets = Vec::new();
        for (conn, t, data) in &msgs {
            offsets.push((*conn, *t, chunk.len() as u32));
            let mut h = Vec::new();
            field(&mut h, "op", &[0x02]);
            field(&mut h, "conn", &conn.to_le_bytes());
            field(&mut h, "time", &time_bytes(*t));
            record(&mut chunk, &h, data);
        }
        let packed = compress(compression, &chunk, bag)?;
        let mut out = Vec::with_capacity(packed.len() + 256);
        let mut h = Vec::new();
        field(&mut h, "op", &[0x05]);
        field(&mut h, "compression", compression.name().as_bytes());
        field(&mut h, "size", &(chunk.len() as u32).to_le_bytes());
        record(&mut out, &h, &packed);
        for (conn, t, off) in &offsets {
            let mut h = Vec::new();
            field(&mut h, "op", &[0x04]);
            field(&mut h, "ver", &1u32.to_le_bytes());
            field(&mut h, "conn", &conn.to_le_bytes());
            field(&mut h, "count", &1u32.to_le_bytes());
            let mut d = time_bytes(*t).to_vec();
            d.extend_from_slice(&off.to_le_bytes());
            record(&mut out, &h, &d);
        }
        let (start, end) = (t_rgb.min(t_d), t_rgb.max(t_d));
        chunk_infos.push((pos, start, end));
        w.write_all(&out).map_err(io)?;
        pos += out.len() as u64;
    }
    let index_pos = pos;
    let mut tail = Vec::new();
    for (id, c) in conns.iter().enumerate() {
        connection_record(&mut tail, id as u32, c);
    }
    for (chunk_pos, start, end) in &chunk_infos {
        let mut h = Vec::new();
        field(&mut h, "op", &[0x06]);
        field(&mut h, "ver", &1u32.to_le_bytes());
        field(&mut h, "chunk_pos", &chunk_pos.to_le_bytes());
        field(&mut h, "start_time", &time_bytes(*start));
        field(&mut h, "end_time", &time_bytes(*end));
        field(&mut h, "count", &3u32.to_le_bytes());
        let mut d = Vec::new();
        for c in 0..3u32 {
            d.extend_from_slice(&c.to_le_bytes());
            d.extend_from_slice(&1u32.to_le_bytes());
        }
        record(&mut tail, &h, &d);
    }
    w.write_all(&tail).map_err(io)?;
    w.seek(SeekFrom::Start(13)).map_err(io)?;
    w.write_all(&bag_header(index_pos, conns.len() as u32, chunk_infos.len() as u32)).map_err(io)?;
    let file = w.into_inner().map_err(|e| DataError::io(&tmp, e.into_error()))?;
    file.sync_all().map_err(io)?;
    drop(file);
    std::fs::rename(&tmp, bag).map_err(|e| DataError::io(bag, e))?;
    Ok(rgb.len())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The 93-byte sensor_msgs/Image test vector made by the rosbags library.
    #[test]
    fn image_serialisation_matches_the_rosbags_vector() {
        let values: Vec<u8> = (0..24u16).flat_map(|i| (500 + 100 * i).to_le_bytes()).collect();
        let m = image_msg(
            &MsgHeader { seq: 0, stamp: (1311868164, 5000), frame_id: "cam" },
            6,
            4,
            "16UC1",
            12,
            &values,
        );
        assert_eq!(m.len(), 93);
        let head = "000000000485314e8813000003000000636";
        let hex: String = m.iter().map(|b| format!("{b:02x}")).collect();
        assert!(hex.starts_with(head), "{hex}");
        assert!(hex.contains("0400000006000000050000003136554331000c00000030000000f4015802"), "{hex}");
    }

    #[test]
    fn ros_time_splits_seconds() {
        assert_eq!(ros_time(1305031102.175304), (1305031102, 175304000));
        assert_eq!(bag_header(5, 3, 2).len(), 4096);
    }
}
