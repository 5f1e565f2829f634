//! Detection batches: images letterboxed to the square network input, and the ground-truth boxes
//! of the whole batch as one list of `(image index, class, cx, cy, w, h)` rows normalised to the
//! input (YOLOv5's target layout).

use burn::data::dataloader::batcher::Batcher;
use burn::tensor::{Device, Tensor, TensorData};
use image::RgbImage;
use image::imageops::{FilterType, resize};

/// One ground-truth box in a batch, normalised to the network input.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TargetBox {
    /// Image index in the batch.
    pub image: usize,
    /// Class index.
    pub class: usize,
    /// Centre x in [0, 1].
    pub cx: f32,
    /// Centre y in [0, 1].
    pub cy: f32,
    /// Width in [0, 1].
    pub w: f32,
    /// Height in [0, 1].
    pub h: f32,
}

/// One labelled box of one image, normalised to that image (a YOLO label-file row).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LabelBox {
    /// Class index.
    pub class: usize,
    /// Centre x in [0, 1].
    pub cx: f32,
    /// Centre y in [0, 1].
    pub cy: f32,
    /// Width in [0, 1].
    pub w: f32,
    /// Height in [0, 1].
    pub h: f32,
}

/// A batch for the detector and its loss.
#[derive(Debug, Clone)]
pub struct DetectionBatch {
    /// `[N, 3, S, S]` RGB in [0, 1].
    pub images: Tensor<4>,
    /// All boxes of the batch.
    pub targets: Vec<TargetBox>,
}

/// One image with its labels, before letterboxing.
#[derive(Debug, Clone)]
pub struct DetectionItem {
    /// The RGB image at its own size.
    pub image: RgbImage,
    /// Its boxes, normalised to the image.
    pub labels: Vec<LabelBox>,
}

/// The resize-and-pad that maps a source image into the square input (YOLOv5 `letterbox`:
/// keep the aspect ratio, pad the short side equally with grey 114).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Letterbox {
    /// Source pixels → input pixels.
    pub scale: f32,
    /// Left padding in input pixels.
    pub pad_x: u32,
    /// Top padding in input pixels.
    pub pad_y: u32,
    /// Resized width before padding.
    pub inner_w: u32,
    /// Resized height before padding.
    pub inner_h: u32,
    /// Square input side.
    pub size: u32,
    /// Source width.
    pub source_w: u32,
    /// Source height.
    pub source_h: u32,
}

impl Letterbox {
    /// The letterbox of a `width × height` image into a `size × size` input.
    pub fn new(width: u32, height: u32, size: u32) -> Self {
        let scale = (size as f32 / width.max(1) as f32).min(size as f32 / height.max(1) as f32);
        let inner_w = ((width as f32 * scale).round() as u32).clamp(1, size);
        let inner_h = ((height as f32 * scale).round() as u32).clamp(1, size);
        Self {
            scale,
            pad_x: (size - inner_w) / 2,
            pad_y: (size - inner_h) / 2,
            inner_w,
            inner_h,
            size,
            source_w: width,
            source_h: height,
        }
    }

    /// Resizes and pads `image` into the input square.
    pub fn apply(&self, image: &RgbImage) -> RgbImage {
        let inner = resize(image, self.inner_w, self.inner_h, FilterType::Triangle);
        let mut out = RgbImage::from_pixel(self.size, self.size, image::Rgb([114, 114, 114]));
        image::imageops::replace(&mut out, &inner, self.pad_x as i64, self.pad_y as i64);
        out
    }

    /// A label normalised to the source image → normalised to the input.
    pub fn label_to_input(&self, l: &LabelBox) -> LabelBox {
        let s = self.size as f32;
        LabelBox {
            class: l.class,
            cx: (l.cx * self.inner_w as f32 + self.pad_x as f32) / s,
            cy: (l.cy * self.inner_h as f32 + self.pad_y as f32) / s,
            w: l.w * self.inner_w as f32 / s,
            h: l.h * self.inner_h as f32 / s,
        }
    }

    /// A box `[x_min, y_min, x_max, y_max]` in input pixels → source pixels, clipped to the
    /// source image (the `detections.jsonl` coordinates, docs/formats.md).
    pub fn bbox_to_source(&self, b: [f32; 4]) -> [f32; 4] {
        let sx = self.inner_w as f32 / self.source_w.max(1) as f32;
        let sy = self.inner_h as f32 / self.source_h.max(1) as f32;
        let (w, h) = (self.source_w as f32, self.source_h as f32);
        [
            ((b[0] - self.pad_x as f32) / sx).clamp(0.0, w),
            ((b[1] - self.pad_y as f32) / sy).clamp(0.0, h),
            ((b[2] - self.pad_x as f32) / sx).clamp(0.0, w),
            ((b[3] - self.pad_y as f32) / sy).clamp(0.0, h),
        ]
    }
}

/// `[3, S, S]` floats in [0, 1], channel-major, of a square RGB image.
pub fn image_to_chw(image: &RgbImage) -> Vec<f32> {
    let (w, h) = image.dimensions();
    let plane = (w * h) as usize;
    let mut out = vec![0.0f32; 3 * plane];
    for (i, p) in image.pixels().enumerate() {
        for c in 0..3 {
            out[c * plane + i] = p.0[c] as f32 / 255.0;
        }
    }
    out
}

/// Letterboxes items into a [`DetectionBatch`] for a square input of side `input_size`.
#[derive(Debug, Clone, Copy)]
pub struct DetectionBatcher {
    /// Network input side.
    pub input_size: u32,
}

impl DetectionBatcher {
    /// A batcher for `input_size × input_size` inputs.
    pub fn new(input_size: u32) -> Self {
        Self { input_size }
    }
}

impl Batcher<DetectionItem, DetectionBatch> for DetectionBatcher {
    fn batch(&self, items: Vec<DetectionItem>, device: &Device) -> DetectionBatch {
        let s = self.input_size as usize;
        let mut pixels = Vec::with_capacity(items.len() * 3 * s * s);
        let mut targets = Vec::new();
        for (index, item) in items.iter().enumerate() {
            let (w, h) = item.image.dimensions();
            let lb = Letterbox::new(w, h, self.input_size);
            pixels.extend(image_to_chw(&lb.apply(&item.image)));
            targets.extend(item.labels.iter().map(|l| {
                let l = lb.label_to_input(l);
                TargetBox { image: index, class: l.class, cx: l.cx, cy: l.cy, w: l.w, h: l.h }
            }));
        }
        let images = Tensor::from_data(TensorData::new(pixels, [items.len(), 3, s, s]), device);
        DetectionBatch { images, targets }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn letterbox_maps_labels_and_boxes_both_ways() {
        // 200×100 into 160: scale 0.8, 160×80 inner, 40 px bars top and bottom.
        let lb = Letterbox::new(200, 100, 160);
        assert_eq!((lb.inner_w, lb.inner_h, lb.pad_x, lb.pad_y), (160, 80, 0, 40));
        let l = lb.label_to_input(&LabelBox { class: 3, cx: 0.5, cy: 0.25, w: 0.5, h: 0.5 });
        assert_eq!(l.class, 3);
        assert!((l.cy - (0.25 * 80.0 + 40.0) / 160.0).abs() < 1e-6);
        assert!((l.h - 0.25).abs() < 1e-6 && (l.w - 0.5).abs() < 1e-6);
        // The same box in input pixels maps back to source pixels [50, 0, 150, 50].
        let b = [
            (l.cx - l.w / 2.0) * 160.0,
            (l.cy - l.h / 2.0) * 160.0,
            (l.cx + l.w / 2.0) * 160.0,
            (l.cy + l.h / 2.0) * 160.0,
        ];
        let src = lb.bbox_to_source(b);
        for (got, want) in src.iter().zip([50.0, 0.0, 150.0, 50.0]) {
            assert!((got - want).abs() < 1e-3, "{src:?}");
        }
    }

    #[test]
    fn batcher_stacks_images_and_indexes_targets() {
        let device = Device::flex();
        let item = |v: u8, class| DetectionItem {
            image: RgbImage::from_pixel(64, 32, image::Rgb([v, v, v])),
            labels: vec![LabelBox { class, cx: 0.5, cy: 0.5, w: 0.2, h: 0.2 }],
        };
        let batch = DetectionBatcher::new(64).batch(vec![item(255, 1), item(0, 4)], &device);
        assert_eq!(batch.images.dims(), [2, 3, 64, 64]);
        assert_eq!(batch.targets.len(), 2);
        assert_eq!((batch.targets[1].image, batch.targets[1].class), (1, 4));
        assert!((batch.targets[0].h - 0.1).abs() < 1e-6);
        let data = batch.images.into_data().try_to_vec::<f32>().unwrap();
        // Pixel (row 0) is padding grey; pixel (row 32) is the white image.
        assert!((data[0] - 114.0 / 255.0).abs() < 1e-6);
        assert!((data[32 * 64] - 1.0).abs() < 1e-6);
        assert!(data[3 * 64 * 64 + 32 * 64].abs() < 1e-6);
    }
}
