//! Up-front checks of every crop's files, so training fails at start-up with one error naming the
//! file rather than minutes later inside a loader thread.
//!
//! Only the image headers are read (existence, format, size, colour type), which costs a few
//! kilobytes per file; a file whose header is fine but whose body is truncated is still caught at
//! load time, as an `Err` from the loader naming the file.

use std::path::Path;

use image::{ColorType, ImageDecoder, ImageReader};

use crate::error::{DataError, Result};

/// What a crop file has to be.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FileRole {
    Rgb,
    Depth,
    Mask,
}

/// Reads a file's image header and checks its colour type for `role`; returns (width, height).
pub fn check_header(path: &Path, role: FileRole) -> Result<(u32, u32)> {
    let reader =
        ImageReader::open(path).and_then(|r| r.with_guessed_format()).map_err(|e| DataError::io(path, e))?;
    if reader.format().is_none() {
        return Err(DataError::image(path, "not a recognised image format"));
    }
    let decoder = reader.into_decoder().map_err(|e| DataError::image(path, e.to_string()))?;
    let (w, h) = decoder.dimensions();
    let colour = decoder.color_type();
    let eight_bit = matches!(colour, ColorType::L8 | ColorType::La8 | ColorType::Rgb8 | ColorType::Rgba8);
    let ok = match role {
        FileRole::Rgb | FileRole::Mask => eight_bit,
        FileRole::Depth => colour == ColorType::L16,
    };
    if !ok {
        let want = match role {
            FileRole::Rgb => "an 8-bit colour image",
            FileRole::Mask => "an 8-bit mask",
            FileRole::Depth => "a 16-bit single-channel depth image",
        };
        return Err(DataError::image(path, format!("expected {want}, found {colour:?}")));
    }
    if w == 0 || h == 0 {
        return Err(DataError::image(path, "image has no pixels"));
    }
    Ok((w, h))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::image_io::{Depth16, write_png};
    use image::{DynamicImage, RgbImage};

    #[test]
    fn roles_and_missing_files() {
        let dir = tempfile::tempdir().unwrap();
        let rgb = dir.path().join("a_crop.png");
        let depth = dir.path().join("a_depthcrop.png");
        write_png(&rgb, &DynamicImage::ImageRgb8(RgbImage::new(5, 3))).unwrap();
        write_png(&depth, &DynamicImage::ImageLuma16(Depth16::new(5, 3))).unwrap();
        assert_eq!(check_header(&rgb, FileRole::Rgb).unwrap(), (5, 3));
        assert_eq!(check_header(&depth, FileRole::Depth).unwrap(), (5, 3));
        let err = check_header(&rgb, FileRole::Depth).unwrap_err().to_string();
        assert!(err.contains("a_crop.png") && err.contains("16-bit"), "{err}");
        let err = check_header(&depth, FileRole::Rgb).unwrap_err().to_string();
        assert!(err.contains("a_depthcrop.png") && err.contains("8-bit"), "{err}");
        let missing = dir.path().join("gone.png");
        let err = check_header(&missing, FileRole::Rgb).unwrap_err().to_string();
        assert!(err.contains("gone.png"), "{err}");
        let junk = dir.path().join("junk.png");
        std::fs::write(&junk, b"not an image").unwrap();
        let err = check_header(&junk, FileRole::Rgb).unwrap_err().to_string();
        assert!(err.contains("junk.png"), "{err}");
    }
}
