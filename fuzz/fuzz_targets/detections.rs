//! `detections.jsonl` from arbitrary text: never panic; every accepted box is ordered and finite
//! and every probability vector has one entry per material.
#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;
use matmap_data::detections::parse_detections;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    if let Ok(frames) = parse_detections(text, Path::new("detections.jsonl")) {
        for d in frames.iter().flat_map(|f| &f.detections) {
            let [x0, y0, x1, y1] = d.bbox;
            assert!(x0.is_finite() && y0.is_finite() && x1 > x0 && y1 > y0);
            assert!(d.material_probs.as_ref().is_none_or(|p| p.len() == 11));
        }
    }
});
