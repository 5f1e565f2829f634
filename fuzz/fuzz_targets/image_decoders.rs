//! The image decoders behind every reader (PNG/JPEG RGB, 16-bit depth, masks) on arbitrary bytes:
//! errors, never panics or unbounded allocations.
#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;
use matmap_data::image_io;

fuzz_target!(|data: &[u8]| {
    let origin = Path::new("fuzz.png");
    if let Ok(img) = image_io::decode(data, origin) {
        let (w, h) = (img.width(), img.height());
        if let Ok(rgb) = image_io::rgb_from(img.clone(), origin) {
            assert_eq!((rgb.width(), rgb.height()), (w, h));
        }
        if let Ok(d) = image_io::depth16_from(img, origin) {
            assert_eq!(d.as_raw().len(), (w * h) as usize);
        }
    }
});
