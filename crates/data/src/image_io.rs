//! Image and depth codecs with errors that name the file.
//!
//! Depth images are 16-bit single-channel PNGs; the readers check the bit depth instead of
//! silently converting an 8-bit image (a common way to get a wrong map without any error).

use std::io::Cursor;
use std::path::Path;

use image::{DynamicImage, ImageBuffer, ImageFormat, Luma, RgbImage};

use crate::error::{DataError, Result};

/// A 16-bit depth image in the units of its source (TUM: 1/5000 m, Washington: mm).
pub type Depth16 = ImageBuffer<Luma<u16>, Vec<u16>>;
/// A single-channel 8-bit image (masks, label images).
pub type Gray8 = ImageBuffer<Luma<u8>, Vec<u8>>;

fn read_bytes(path: &Path) -> Result<Vec<u8>> {
    std::fs::read(path).map_err(|e| DataError::io(path, e))
}

/// Decodes an image from memory; `origin` names the file or message it came from.
pub fn decode(bytes: &[u8], origin: &Path) -> Result<DynamicImage> {
    let format = image::guess_format(bytes).map_err(|e| DataError::image(origin, e.to_string()))?;
    let mut reader = image::ImageReader::with_format(Cursor::new(bytes), format);
    // Bound allocation so a corrupt header cannot ask for gigabytes.
    let mut limits = image::Limits::default();
    limits.max_alloc = Some(1 << 30);
    reader.limits(limits);
    reader.decode().map_err(|e| DataError::image(origin, e.to_string()))
}

/// Width and height from an image file's header only, without decoding its pixels.
pub fn dimensions(path: &Path) -> Result<(u32, u32)> {
    image::ImageReader::open(path)
        .map_err(|e| DataError::io(path, e))?
        .with_guessed_format()
        .map_err(|e| DataError::io(path, e))?
        .into_dimensions()
        .map_err(|e| DataError::image(path, e.to_string()))
}

/// Reads an 8-bit colour image (RGB; grey or RGBA inputs are converted, 16-bit is rejected).
pub fn read_rgb(path: &Path) -> Result<RgbImage> {
    rgb_from(decode(&read_bytes(path)?, path)?, path)
}

pub fn rgb_from(img: DynamicImage, origin: &Path) -> Result<RgbImage> {
    match img {
        DynamicImage::ImageRgb8(i) => Ok(i),
        DynamicImage::ImageRgba8(_) | DynamicImage::ImageLuma8(_) | DynamicImage::ImageLumaA8(_) => {
            Ok(img.to_rgb8())
        }
        other => Err(DataError::image(
            origin,
            format!("expected an 8-bit colour image, found {:?}", other.color()),
        )),
    }
}

/// Reads a 16-bit single-channel depth PNG; anything else is an error naming what was found.
pub fn read_depth16(path: &Path) -> Result<Depth16> {
    depth16_from(decode(&read_bytes(path)?, path)?, path)
}

pub fn depth16_from(img: DynamicImage, origin: &Path) -> Result<Depth16> {
    match img {
        DynamicImage::ImageLuma16(i) => Ok(i),
        other => Err(DataError::image(
            origin,
            format!("expected a 16-bit single-channel depth image, found {:?}", other.color()),
        )),
    }
}

/// Reads a mask (any 8-bit image, JPEG included) and thresholds it: value > `threshold` is foreground.
pub fn read_mask(path: &Path, threshold: u8) -> Result<Gray8> {
    let img = decode(&read_bytes(path)?, path)?;
    let gray = match img {
        DynamicImage::ImageLuma16(_) | DynamicImage::ImageRgb16(_) | DynamicImage::ImageRgba16(_) => {
            return Err(DataError::image(path, "expected an 8-bit mask, found a 16-bit image"));
        }
        other => other.to_luma8(),
    };
    Ok(ImageBuffer::from_fn(gray.width(), gray.height(), |x, y| {
        Luma([if gray.get_pixel(x, y)[0] > threshold { 255 } else { 0 }])
    }))
}

/// Reads an 8-bit single-channel label image (material indices); other kinds are rejected.
pub fn read_gray8(path: &Path) -> Result<Gray8> {
    match decode(&read_bytes(path)?, path)? {
        DynamicImage::ImageLuma8(i) => Ok(i),
        other => Err(DataError::image(
            path,
            format!("expected an 8-bit single-channel image, found {:?}", other.color()),
        )),
    }
}

/// Writes a PNG atomically (temporary file + rename) so a kill never leaves a half-written frame.
pub fn write_png(path: &Path, img: &DynamicImage) -> Result<()> {
    let mut buf = Vec::new();
    img.write_to(&mut Cursor::new(&mut buf), ImageFormat::Png)
        .map_err(|e| DataError::image(path, e.to_string()))?;
    crate::fsutil::write_atomic(path, &buf)
}

/// As [`write_png`] without `fsync` (see [`crate::fsutil::write_atomic_nosync`]): for bulk frames.
pub fn write_png_nosync(path: &Path, img: &DynamicImage) -> Result<()> {
    let mut buf = Vec::new();
    img.write_to(&mut Cursor::new(&mut buf), ImageFormat::Png)
        .map_err(|e| DataError::image(path, e.to_string()))?;
    crate::fsutil::write_atomic_nosync(path, &buf)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn depth_round_trip_and_wrong_bit_depth() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("d.png");
        let d = Depth16::from_fn(7, 5, |x, y| Luma([(x * 1000 + y) as u16]));
        write_png(&p, &DynamicImage::ImageLuma16(d.clone())).unwrap();
        assert_eq!(read_depth16(&p).unwrap(), d);
        let q = dir.path().join("rgb.png");
        write_png(&q, &DynamicImage::ImageRgb8(RgbImage::new(3, 3))).unwrap();
        let err = read_depth16(&q).unwrap_err().to_string();
        assert!(err.contains("rgb.png") && err.contains("16-bit"), "{err}");
    }

    #[test]
    fn truncated_png_is_an_error_naming_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("t.png");
        write_png(&p, &DynamicImage::ImageRgb8(RgbImage::from_pixel(64, 64, image::Rgb([9, 8, 7])))).unwrap();
        let bytes = std::fs::read(&p).unwrap();
        std::fs::write(&p, &bytes[..bytes.len() / 2]).unwrap();
        let err = read_rgb(&p).unwrap_err().to_string();
        assert!(err.contains("t.png"), "{err}");
    }
}
