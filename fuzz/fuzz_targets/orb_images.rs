//! ORB extraction on small and odd images (any side from 1 to 255 px, any pixels): never panic;
//! one descriptor per keypoint, every keypoint inside the image.
#![no_main]

use libfuzzer_sys::fuzz_target;
use matmap_slam::config::SlamConfig;
use matmap_slam::orb::image::GrayImage;

fuzz_target!(|data: &[u8]| {
    let [w, h, rest @ ..] = data else { return };
    let (w, h) = (*w as usize, *h as usize);
    if w == 0 || h == 0 || rest.len() < w * h {
        return;
    }
    let image = GrayImage::from_pixels(w, h, &rest[..w * h], 0);
    let extractor = SlamConfig::default().orb.init();
    let (kps, descs) = extractor.extract(&image);
    assert_eq!(kps.len(), descs.len());
    for k in &kps {
        assert!(k.x > -1.0 && k.y > -1.0 && k.x < w as f32 && k.y < h as f32, "{k:?} in {w}x{h}");
    }
});
