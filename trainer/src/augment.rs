//! Augmentation as in the reference (YOLOv5's `random_perspective` without shear/perspective,
//! `augment_hsv`, horizontal flip) and letterboxing, applied identically to the image, the
//! target and the loss mask.
//!
//! Geometry is one affine map from source pixel coordinates to network-canvas coordinates, with
//! pixel centres at integers (the `calib` convention). The image is resampled bilinearly through
//! the inverse map; dense masks with the nearest pixel; **sparse masks are moved as points**
//! (each marked source pixel is mapped forward and lands on the nearest canvas pixel), so no
//! lidar point is invented or smeared by resampling. Canvas pixels whose source lies outside the
//! image (letterbox bars, pixels the warp brings in) are marked invalid and get loss mask 0.

use image::RgbImage;
use rand::Rng;
use serde::{Deserialize, Serialize};

/// Augmentation ranges (the reference's defaults).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct AugmentParams {
    /// Apply augmentation to training samples at all. Default true.
    pub enabled: bool,
    /// Rotation about the image centre, uniform in `+-rotation_deg` (degrees). Default 10.
    pub rotation_deg: f64,
    /// Smallest scale factor (unitless). Default 0.875.
    pub scale_min: f64,
    /// Largest scale factor (unitless). Default 1.25.
    pub scale_max: f64,
    /// Translation, uniform in `+-shift` times the image width / height (fraction). Default 0.1.
    pub shift: f64,
    /// Hue gain: hue multiplied by `1 + u * hsv_h`, `u` uniform in `[-1, 1]`. Default 0.015.
    pub hsv_h: f64,
    /// Saturation gain (as `hsv_h`). Default 0.7.
    pub hsv_s: f64,
    /// Value gain (as `hsv_h`). Default 0.4.
    pub hsv_v: f64,
    /// Probability of a horizontal flip. Default 0.5.
    pub hflip: f64,
}

impl Default for AugmentParams {
    fn default() -> Self {
        Self {
            enabled: true,
            rotation_deg: 10.0,
            scale_min: 0.875,
            scale_max: 1.25,
            shift: 0.1,
            hsv_h: 0.015,
            hsv_s: 0.7,
            hsv_v: 0.4,
            hflip: 0.5,
        }
    }
}

/// A 2-D affine map `(x, y) -> (a x + b y + c, d x + e y + f)`, stored as `[a, b, c, d, e, f]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Affine(pub [f64; 6]);

impl Affine {
    /// The identity.
    pub fn identity() -> Self {
        Self([1.0, 0.0, 0.0, 0.0, 1.0, 0.0])
    }

    /// Applies the map to a point.
    pub fn apply(&self, x: f64, y: f64) -> (f64, f64) {
        let m = &self.0;
        (m[0] * x + m[1] * y + m[2], m[3] * x + m[4] * y + m[5])
    }

    /// `self` after `first`: `(self ∘ first)(p) = self(first(p))`.
    pub fn then_after(&self, first: &Affine) -> Affine {
        let a = &self.0;
        let b = &first.0;
        Affine([
            a[0] * b[0] + a[1] * b[3],
            a[0] * b[1] + a[1] * b[4],
            a[0] * b[2] + a[1] * b[5] + a[2],
            a[3] * b[0] + a[4] * b[3],
            a[3] * b[1] + a[4] * b[4],
            a[3] * b[2] + a[4] * b[5] + a[5],
        ])
    }

    /// The inverse map (`None` when singular).
    pub fn inverse(&self) -> Option<Affine> {
        let m = &self.0;
        let det = m[0] * m[4] - m[1] * m[3];
        if det.abs() < 1e-12 {
            return None;
        }
        let (a, b, d, e) = (m[4] / det, -m[1] / det, -m[3] / det, m[0] / det);
        Some(Affine([
            a,
            b,
            -(a * m[2] + b * m[5]),
            d,
            e,
            -(d * m[2] + e * m[5]),
        ]))
    }
}

/// The letterbox map from a `w x h` image onto an `out_w x out_h` canvas: uniform scale
/// `min(out_w / w, out_h / h)` (keeps aspect), centred, bars on the short side. Image edges map to
/// canvas edges (pixel centres at integers: `x' + 1/2 = s (x + 1/2) + pad`).
pub fn letterbox(w: u32, h: u32, out_w: u32, out_h: u32) -> Affine {
    let s = (out_w as f64 / w as f64).min(out_h as f64 / h as f64);
    let pad_x = (out_w as f64 - s * w as f64) / 2.0;
    let pad_y = (out_h as f64 - s * h as f64) / 2.0;
    Affine([s, 0.0, pad_x + 0.5 * s - 0.5, 0.0, s, pad_y + 0.5 * s - 0.5])
}

/// A random geometric augmentation of a `w x h` image onto itself: flip, rotation and scale about
/// the centre, then a shift.
pub fn random_affine<R: Rng>(p: &AugmentParams, w: u32, h: u32, rng: &mut R) -> Affine {
    let cx = (w as f64 - 1.0) / 2.0;
    let cy = (h as f64 - 1.0) / 2.0;
    let flip = rng.gen::<f64>() < p.hflip;
    let angle = rng.gen_range(-1.0..=1.0) * p.rotation_deg.to_radians();
    let scale = if p.scale_max > p.scale_min {
        rng.gen_range(p.scale_min..=p.scale_max)
    } else {
        p.scale_min
    };
    let tx = rng.gen_range(-1.0..=1.0) * p.shift * w as f64;
    let ty = rng.gen_range(-1.0..=1.0) * p.shift * h as f64;
    let fx = if flip { -1.0 } else { 1.0 };
    // Centre, flip, rotate + scale, move back and shift.
    let (c, s) = (angle.cos() * scale, angle.sin() * scale);
    let to_c = Affine([fx, 0.0, -fx * cx, 0.0, 1.0, -cy]);
    let rs = Affine([c, -s, cx + tx, s, c, cy + ty]);
    rs.then_after(&to_c)
}

/// Random HSV gains `[h, s, v]`, each `1 + u * gain` with `u` uniform in `[-1, 1]`.
pub fn random_hsv_gains<R: Rng>(p: &AugmentParams, rng: &mut R) -> [f64; 3] {
    [p.hsv_h, p.hsv_s, p.hsv_v].map(|g| 1.0 + rng.gen_range(-1.0..=1.0) * g)
}

/// Applies HSV gains in place as YOLOv5's `augment_hsv`: hue multiplied (modulo the circle),
/// saturation and value multiplied and clipped.
pub fn apply_hsv(img: &mut RgbImage, gains: [f64; 3]) {
    if gains == [1.0, 1.0, 1.0] {
        return;
    }
    for px in img.pixels_mut() {
        let [r, g, b] = px.0.map(|c| c as f64 / 255.0);
        let (h, s, v) = rgb_to_hsv(r, g, b);
        let h = (h * gains[0]).rem_euclid(1.0);
        let s = (s * gains[1]).clamp(0.0, 1.0);
        let v = (v * gains[2]).clamp(0.0, 1.0);
        let (r, g, b) = hsv_to_rgb(h, s, v);
        px.0 = [r, g, b].map(|c| (c * 255.0).round().clamp(0.0, 255.0) as u8);
    }
}

fn rgb_to_hsv(r: f64, g: f64, b: f64) -> (f64, f64, f64) {
    let max = r.max(g).max(b);
    let min = r.min(g).min(b);
    let d = max - min;
    let h = if d == 0.0 {
        0.0
    } else if max == r {
        ((g - b) / d).rem_euclid(6.0) / 6.0
    } else if max == g {
        ((b - r) / d + 2.0) / 6.0
    } else {
        ((r - g) / d + 4.0) / 6.0
    };
    let s = if max == 0.0 { 0.0 } else { d / max };
    (h, s, max)
}

fn hsv_to_rgb(h: f64, s: f64, v: f64) -> (f64, f64, f64) {
    let h6 = h * 6.0;
    let i = h6.floor();
    let f = h6 - i;
    let (p, q, t) = (v * (1.0 - s), v * (1.0 - s * f), v * (1.0 - s * (1.0 - f)));
    match (i as i64).rem_euclid(6) {
        0 => (v, t, p),
        1 => (q, v, p),
        2 => (p, v, t),
        3 => (p, q, v),
        4 => (t, p, v),
        _ => (v, p, q),
    }
}

/// Grey value of canvas pixels without a source (YOLOv5's letterbox colour).
pub const FILL: u8 = 114;

/// Warps `img` through `a` (source -> canvas) onto an `out_w x out_h` canvas with bilinear
/// sampling. Returns the canvas and, per canvas pixel, whether its source lies inside the image.
pub fn warp_image(img: &RgbImage, a: &Affine, out_w: u32, out_h: u32) -> (RgbImage, Vec<bool>) {
    let (w, h) = img.dimensions();
    let inv = a.inverse().unwrap_or_else(Affine::identity);
    let mut out = RgbImage::from_pixel(out_w, out_h, image::Rgb([FILL; 3]));
    let mut valid = vec![false; (out_w * out_h) as usize];
    let raw = img.as_raw();
    for y in 0..out_h {
        for x in 0..out_w {
            let (u, v) = inv.apply(x as f64, y as f64);
            if u < -0.5 || v < -0.5 || u > w as f64 - 0.5 || v > h as f64 - 0.5 {
                continue;
            }
            valid[(y * out_w + x) as usize] = true;
            let u = u.clamp(0.0, w as f64 - 1.0);
            let v = v.clamp(0.0, h as f64 - 1.0);
            let (x0, y0) = (u.floor() as u32, v.floor() as u32);
            let (x1, y1) = ((x0 + 1).min(w - 1), (y0 + 1).min(h - 1));
            let (fx, fy) = (u - x0 as f64, v - y0 as f64);
            let at = |xx: u32, yy: u32, c: usize| raw[((yy * w + xx) * 3) as usize + c] as f64;
            let mut px = [0u8; 3];
            for (c, p) in px.iter_mut().enumerate() {
                let top = at(x0, y0, c) * (1.0 - fx) + at(x1, y0, c) * fx;
                let bot = at(x0, y1, c) * (1.0 - fx) + at(x1, y1, c) * fx;
                *p = (top * (1.0 - fy) + bot * fy).round().clamp(0.0, 255.0) as u8;
            }
            out.put_pixel(x, y, image::Rgb(px));
        }
    }
    (out, valid)
}

/// Warps a dense mask (`w x h`, row-major bytes) through `a` with nearest-neighbour sampling.
/// Canvas pixels without a source get `None`.
pub fn warp_nearest(
    mask: &[u8],
    w: u32,
    h: u32,
    a: &Affine,
    out_w: u32,
    out_h: u32,
) -> Vec<Option<u8>> {
    let inv = a.inverse().unwrap_or_else(Affine::identity);
    let mut out = vec![None; (out_w * out_h) as usize];
    for y in 0..out_h {
        for x in 0..out_w {
            let (u, v) = inv.apply(x as f64, y as f64);
            let (iu, iv) = ((u + 0.5).floor(), (v + 0.5).floor());
            if iu < 0.0 || iv < 0.0 || iu >= w as f64 || iv >= h as f64 {
                continue;
            }
            out[(y * out_w + x) as usize] = Some(mask[(iv as u32 * w + iu as u32) as usize]);
        }
    }
    out
}

/// Moves sparse points `(x, y, value)` through `a`: each lands on the nearest canvas pixel
/// (`floor(u + 1/2)`); those outside the canvas are dropped. Returns `(canvas index, value)`.
pub fn move_points(
    points: &[(u32, u32, u8)],
    a: &Affine,
    out_w: u32,
    out_h: u32,
) -> Vec<(usize, u8)> {
    let mut out = Vec::with_capacity(points.len());
    for &(x, y, val) in points {
        let (u, v) = a.apply(x as f64, y as f64);
        let (iu, iv) = ((u + 0.5).floor(), (v + 0.5).floor());
        if iu < 0.0 || iv < 0.0 || iu >= out_w as f64 || iv >= out_h as f64 {
            continue;
        }
        out.push((iv as usize * out_w as usize + iu as usize, val));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn affine_inverse_roundtrip() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let a = random_affine(&AugmentParams::default(), 64, 32, &mut rng);
        let b = letterbox(64, 32, 96, 64).then_after(&a);
        let inv = b.inverse().unwrap();
        let (x, y) = inv.apply(b.apply(10.0, 20.0).0, b.apply(10.0, 20.0).1);
        assert!((x - 10.0).abs() < 1e-9 && (y - 20.0).abs() < 1e-9);
    }

    #[test]
    fn letterbox_maps_edges_to_canvas() {
        // 100x50 onto 64x64: scale 0.64, vertical bars of (64 - 32) / 2 = 16 rows.
        let a = letterbox(100, 50, 64, 64);
        let (x0, y0) = a.apply(-0.5, -0.5);
        let (x1, y1) = a.apply(99.5, 49.5);
        assert!(
            (x0 + 0.5).abs() < 1e-9 && (y0 - 15.5).abs() < 1e-9,
            "{x0} {y0}"
        );
        assert!(
            (x1 - 63.5).abs() < 1e-9 && (y1 - 47.5).abs() < 1e-9,
            "{x1} {y1}"
        );
    }

    #[test]
    fn hsv_roundtrip_identity() {
        for rgb in [
            [10u8, 200, 30],
            [255, 0, 0],
            [0, 0, 0],
            [128, 128, 128],
            [3, 70, 250],
        ] {
            let mut img = RgbImage::from_pixel(1, 1, image::Rgb(rgb));
            apply_hsv(&mut img, [1.0, 1.0, 0.999_999]);
            let got = img.get_pixel(0, 0).0;
            for c in 0..3 {
                assert!(
                    (got[c] as i32 - rgb[c] as i32).abs() <= 1,
                    "{rgb:?} -> {got:?}"
                );
            }
        }
    }

    #[test]
    fn flip_moves_points_to_mirror_columns() {
        let p = AugmentParams {
            rotation_deg: 0.0,
            scale_min: 1.0,
            scale_max: 1.0,
            shift: 0.0,
            hflip: 1.0,
            ..Default::default()
        };
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
        let a = random_affine(&p, 10, 4, &mut rng);
        let moved = move_points(&[(0, 1, 255), (9, 3, 7)], &a, 10, 4);
        assert_eq!(moved, vec![(10 + 9, 255), (3 * 10, 7)]);
    }
}
