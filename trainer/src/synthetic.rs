//! A tiny synthetic dataset in the projector's layout, for smoke tests and examples: 64x32
//! images whose road is a grey trapezoid at the bottom on a green/blue background with noise;
//! `points` marks a sparse random 12% of the lower two thirds (as a lidar would), `road` those on
//! the road, `gt` the dense road. Seeded.

use image::{GrayImage, Luma, Rgb, RgbImage};
use rand::{Rng, SeedableRng};
use std::path::Path;

/// Image width (pixels).
pub const W: u32 = 64;
/// Image height (pixels).
pub const H: u32 = 32;

fn is_road(x: u32, y: u32, shift: i32) -> bool {
    // Trapezoid: rows 14..32, half-width growing from 6 to 30 around a shifted centre.
    if y < 14 {
        return false;
    }
    let t = (y - 14) as f64 / 17.0;
    let half = 6.0 + 24.0 * t;
    let c = 32.0 + shift as f64;
    (x as f64 - c).abs() <= half
}

/// Writes `frames` frames (`NNNNNN_image_2.png`) with `images/`, `road/`, `points/`, `gt/` and a
/// `manifest.json` under `dir`.
pub fn write_dataset(dir: &Path, frames: usize, seed: u64) -> std::io::Result<()> {
    let err = |e: image::ImageError| std::io::Error::other(e.to_string());
    for sub in ["images", "road", "points", "gt"] {
        std::fs::create_dir_all(dir.join(sub))?;
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    for f in 0..frames {
        let shift = rng.gen_range(-8..=8);
        let mut img = RgbImage::new(W, H);
        let mut road = GrayImage::new(W, H);
        let mut pts = GrayImage::new(W, H);
        let mut gt = GrayImage::new(W, H);
        for y in 0..H {
            for x in 0..W {
                let r = is_road(x, y, shift);
                let n: i32 = rng.gen_range(-12..=12);
                let base = if r {
                    [128, 128, 128]
                } else if y < 10 {
                    [90, 140, 230] // sky
                } else {
                    [60, 160, 50] // grass
                };
                img.put_pixel(x, y, Rgb(base.map(|c: i32| (c + n).clamp(0, 255) as u8)));
                if r {
                    gt.put_pixel(x, y, Luma([255]));
                }
                if y >= H / 3 && rng.gen::<f64>() < 0.12 {
                    pts.put_pixel(x, y, Luma([255]));
                    if r {
                        road.put_pixel(x, y, Luma([255]));
                    }
                }
            }
        }
        let name = format!("{f:06}_image_2.png");
        img.save(dir.join("images").join(&name)).map_err(err)?;
        road.save(dir.join("road").join(&name)).map_err(err)?;
        pts.save(dir.join("points").join(&name)).map_err(err)?;
        gt.save(dir.join("gt").join(&name)).map_err(err)?;
    }
    std::fs::write(
        dir.join("manifest.json"),
        format!("{{\"frames\": {frames}}}"),
    )
}
