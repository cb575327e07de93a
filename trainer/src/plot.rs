//! Pictures of a run, drawn with the `image` crate: the loss / IoU curve and prediction
//! overlays. Written atomically (`path.tmp`, then rename).

use image::{Rgb, RgbImage};
use std::path::Path;

/// Writes a PNG atomically.
pub fn save_png(img: &RgbImage, path: &Path) -> Result<(), image::ImageError> {
    let mut bytes = std::io::Cursor::new(Vec::new());
    img.write_to(&mut bytes, image::ImageFormat::Png)?;
    crate::atomic::write_atomic(path, bytes.get_ref()).map_err(image::ImageError::IoError)
}

fn line(img: &mut RgbImage, (x0, y0): (f64, f64), (x1, y1): (f64, f64), c: Rgb<u8>) {
    let n = ((x1 - x0).abs().max((y1 - y0).abs()).ceil() as usize).max(1);
    for i in 0..=n {
        let t = i as f64 / n as f64;
        let (x, y) = (x0 + t * (x1 - x0), y0 + t * (y1 - y0));
        for (dx, dy) in [(0i64, 0i64), (1, 0), (0, 1)] {
            let (px, py) = (x.round() as i64 + dx, y.round() as i64 + dy);
            if px >= 0 && py >= 0 && (px as u32) < img.width() && (py as u32) < img.height() {
                img.put_pixel(px as u32, py as u32, c);
            }
        }
    }
}

/// Colour of the training-loss curve (blue).
pub const LOSS_COLOUR: Rgb<u8> = Rgb([40, 90, 220]);
/// Colour of the per-image-mean validation IoU curve (green).
pub const IOU_COLOUR: Rgb<u8> = Rgb([30, 170, 60]);

/// A 640x360 curve plot: training loss per epoch (blue, scaled to its maximum) and validation
/// IoU per epoch (green, on the 0..1 axis), over a light grid of tenths. No text: the values
/// are in `metrics.jsonl`.
pub fn curves(loss: &[f64], iou: &[f64]) -> RgbImage {
    let (w, h, m) = (640u32, 360u32, 20.0);
    let mut img = RgbImage::from_pixel(w, h, Rgb([255, 255, 255]));
    let (pw, ph) = (w as f64 - 2.0 * m, h as f64 - 2.0 * m);
    for k in 0..=10 {
        let y = m + ph * k as f64 / 10.0;
        line(&mut img, (m, y), (m + pw, y), Rgb([225, 225, 225]));
    }
    line(&mut img, (m, m), (m, m + ph), Rgb([0, 0, 0]));
    line(&mut img, (m, m + ph), (m + pw, m + ph), Rgb([0, 0, 0]));
    let n = loss.len().max(iou.len()).max(2);
    let x_of = |i: usize| m + pw * i as f64 / (n - 1) as f64;
    let lmax = loss
        .iter()
        .cloned()
        .filter(|v| v.is_finite())
        .fold(0.0, f64::max)
        .max(1e-12);
    for (vals, scale, c) in [(loss, lmax, LOSS_COLOUR), (iou, 1.0, IOU_COLOUR)] {
        let pts: Vec<(f64, f64)> = vals
            .iter()
            .enumerate()
            .filter(|(_, v)| v.is_finite())
            .map(|(i, v)| (x_of(i), m + ph * (1.0 - (v / scale).clamp(0.0, 1.0))))
            .collect();
        for p in pts.windows(2) {
            line(&mut img, p[0], p[1], c);
        }
        for &p in &pts {
            line(&mut img, (p.0 - 2.0, p.1), (p.0 + 2.0, p.1), c);
        }
    }
    img
}

/// An overlay of a prediction on `canvas`: with ground truth, true positives green, false
/// positives red, misses blue (void truth, NaN, left as the image); without, predicted road
/// green. Blended at 50%.
pub fn overlay(canvas: &RgbImage, prob: &[f32], gt: Option<&[f32]>, threshold: f32) -> RgbImage {
    let mut out = canvas.clone();
    for (i, px) in out.pixels_mut().enumerate() {
        let pred = prob[i] >= threshold;
        let truth = gt.map(|g| g[i]);
        if truth.is_some_and(|t| t.is_nan()) {
            continue; // void: not scored, left as the image
        }
        let colour = match truth.map(|t| t >= 0.5) {
            Some(true) if pred => Some([0u8, 200, 0]),
            Some(false) if pred => Some([220, 0, 0]),
            Some(true) => Some([0, 0, 230]),
            None if pred => Some([0, 200, 0]),
            _ => None,
        };
        if let Some(c) = colour {
            for (v, c) in px.0.iter_mut().zip(c) {
                *v = ((*v as u16 + c as u16) / 2) as u8;
            }
        }
    }
    out
}
