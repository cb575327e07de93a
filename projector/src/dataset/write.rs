//! Atomic output writing (`path.tmp`, then rename) and the overlay picture.

use std::path::Path;

use image::{GrayImage, ImageEncoder, RgbImage};

/// Write `bytes` to `path` with the project's atomic writer ([`durable::write_atomic`]).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    durable::write_atomic(path, bytes)
}

fn io_err(e: image::ImageError) -> std::io::Error {
    std::io::Error::other(e)
}

/// PNG bytes of a grey image.
pub fn png_gray(img: &GrayImage) -> std::io::Result<Vec<u8>> {
    let mut out = Vec::new();
    image::codecs::png::PngEncoder::new(&mut out)
        .write_image(
            img.as_raw(),
            img.width(),
            img.height(),
            image::ExtendedColorType::L8,
        )
        .map_err(io_err)?;
    Ok(out)
}

/// PNG bytes of a colour image.
pub fn png_rgb(img: &RgbImage) -> std::io::Result<Vec<u8>> {
    let mut out = Vec::new();
    image::codecs::png::PngEncoder::new(&mut out)
        .write_image(
            img.as_raw(),
            img.width(),
            img.height(),
            image::ExtendedColorType::Rgb8,
        )
        .map_err(io_err)?;
    Ok(out)
}

/// JPEG bytes (quality 95) of a colour image.
pub fn jpeg_rgb(img: &RgbImage) -> std::io::Result<Vec<u8>> {
    let mut out = Vec::new();
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut out, 95)
        .write_image(
            img.as_raw(),
            img.width(),
            img.height(),
            image::ExtendedColorType::Rgb8,
        )
        .map_err(io_err)?;
    Ok(out)
}

/// The image with road points green (0, 255, 0) and other kept points red (255, 0, 0).
pub fn overlay(img: &RgbImage, road: &GrayImage, points: &GrayImage) -> RgbImage {
    let mut out = img.clone();
    for ((px, &r), &p) in out.pixels_mut().zip(road.as_raw()).zip(points.as_raw()) {
        if r != 0 {
            px.0 = [0, 255, 0];
        } else if p != 0 {
            px.0 = [255, 0, 0];
        }
    }
    out
}

/// `(row, col)` of every set pixel, row-major.
pub fn set_pixels(mask: &GrayImage) -> Vec<[i64; 2]> {
    let w = mask.width() as usize;
    mask.as_raw()
        .iter()
        .enumerate()
        .filter(|(_, &v)| v != 0)
        .map(|(i, _)| [(i / w) as i64, (i % w) as i64])
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn atomic_write_leaves_no_tmp_and_overlay_colours() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.bin");
        write_atomic(&p, b"xyz").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"xyz");
        assert!(!dir.path().join("a.bin.tmp").exists());

        let img = RgbImage::from_pixel(3, 1, image::Rgb([9, 9, 9]));
        let road = GrayImage::from_raw(3, 1, vec![255, 0, 0]).unwrap();
        let pts = GrayImage::from_raw(3, 1, vec![255, 255, 0]).unwrap();
        let o = overlay(&img, &road, &pts);
        assert_eq!(o.as_raw(), &vec![0, 255, 0, 255, 0, 0, 9, 9, 9]);
        assert_eq!(set_pixels(&pts), vec![[0, 0], [0, 1]]);
    }
}
