//! Read throughput of the bag reader: opens each bag given, reads every message in time order
//! and prints MB/s over the file size (and, with `--decode`, also decodes every Image and
//! CompressedImage message). Run through `scripts/bench-rosbag.sh`.
//!
//! Usage: bag_throughput [--decode] BAG...

use std::path::PathBuf;
use std::time::Instant;

use matmap_data::rosbag::{Bag, decode_message};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut decode = false;
    let mut bags = Vec::new();
    for a in std::env::args().skip(1) {
        if a == "--decode" {
            decode = true;
        } else {
            bags.push(PathBuf::from(a));
        }
    }
    if bags.is_empty() {
        return Err("usage: bag_throughput [--decode] BAG...".into());
    }
    for path in bags {
        let file_mb = std::fs::metadata(&path)?.len() as f64 / 1e6;
        let t0 = Instant::now();
        let mut bag = Bag::open(&path)?;
        let open_s = t0.elapsed().as_secs_f64();
        let chunks = bag.chunks().len();
        let kinds = bag.compression_counts();
        let (mut n, mut bytes, mut pixels) = (0usize, 0u64, 0u64);
        let mut images = Vec::new();
        for m in bag.messages(None) {
            let m = m?;
            n += 1;
            bytes += m.data.len() as u64;
            if decode
                && m.connection.msg_type.starts_with("sensor_msgs/")
                && m.connection.msg_type.ends_with("Image")
            {
                images.push(m);
                // Decode in batches so the reader's own time stays separate from the codecs'.
                if images.len() == 16 {
                    pixels += decode_all(&mut images, &path)?;
                }
            }
        }
        pixels += decode_all(&mut images, &path)?;
        let total_s = t0.elapsed().as_secs_f64();
        println!(
            "{}: {file_mb:.1} MB, {chunks} chunks {kinds:?}, {n} messages ({:.1} MB of message data){}; open {open_s:.3} s, total {total_s:.3} s: {:.0} MB/s of file, {:.0} MB/s of messages",
            path.display(),
            bytes as f64 / 1e6,
            if decode { format!(", {pixels} pixels decoded") } else { String::new() },
            file_mb / total_s,
            bytes as f64 / 1e6 / total_s,
        );
    }
    Ok(())
}

fn decode_all(
    images: &mut Vec<matmap_data::rosbag::BagMessage>,
    path: &std::path::Path,
) -> Result<u64, Box<dyn std::error::Error>> {
    let mut px = 0;
    for m in images.drain(..) {
        let img = decode_message(&m, path)?;
        px += img.width as u64 * img.height as u64;
    }
    Ok(px)
}
