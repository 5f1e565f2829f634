//! The ROS1 bag record parser (index path and linear scan) on arbitrary bytes: errors, never
//! panics, hangs or unbounded allocations; messages that parse are decoded as images too.
#![no_main]

use libfuzzer_sys::fuzz_target;
use matmap_data::rosbag::walk_bytes;

fuzz_target!(|data: &[u8]| {
    let _ = walk_bytes(data, false);
    let _ = walk_bytes(data, true);
});
