//! Growing projected points into disks (optional; off by default).

use image::GrayImage;

use crate::frame::PointPixel;
use crate::params::DilateTarget;

/// Offsets `(dc, dr)` of the disk `dc^2 + dr^2 <= r^2`.
fn disk(r: u32) -> Vec<(i64, i64)> {
    let r = r as i64;
    let mut v = Vec::new();
    for dr in -r..=r {
        for dc in -r..=r {
            if dc * dc + dr * dr <= r * r {
                v.push((dc, dr));
            }
        }
    }
    v
}

/// Grow the kept points of `pixels` by a disk of radius `r` pixels into the masks, following
/// `target`. A road disk never covers a pixel that a non-road point hit directly.
pub(crate) fn dilate(
    road: &mut GrayImage,
    points: &mut GrayImage,
    pixels: &[PointPixel],
    r: u32,
    target: DilateTarget,
) {
    let (w, h) = (road.width() as i64, road.height() as i64);
    // Pixels hit directly by a non-road point (and by no road point).
    let blocked: Vec<bool> = points
        .as_raw()
        .iter()
        .zip(road.as_raw())
        .map(|(&p, &q)| p != 0 && q == 0)
        .collect();
    let offsets = disk(r);
    let road_buf: &mut [u8] = road;
    let pts_buf: &mut [u8] = points;
    for p in pixels {
        if !p.road && target == DilateTarget::Road {
            continue;
        }
        for &(dc, dr) in &offsets {
            let (c, rr) = (p.col as i64 + dc, p.row as i64 + dr);
            if c < 0 || rr < 0 || c >= w || rr >= h {
                continue;
            }
            let i = (rr * w + c) as usize;
            if p.road {
                if !blocked[i] {
                    road_buf[i] = 255;
                    pts_buf[i] = 255;
                }
            } else {
                pts_buf[i] = 255;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn disk_sizes() {
        // r = 1: the 4-neighbourhood plus centre; r = 2: 13 pixels (hand count: 1 + 3 + 5 + 3 + 1).
        assert_eq!(disk(1).len(), 5);
        assert_eq!(disk(2).len(), 13);
    }
}
