//! Robust plane fits: PCA over accumulated moments, RANSAC against outliers, and the per-bin
//! ground fit (lowest-point seeds, RANSAC, PCA refinement).

use nalgebra::{Matrix3, SymmetricEigen, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// A plane `normal . p + offset = 0`.
///
/// Sign convention: `normal` is a unit vector pointing **up** (non-negative z in the frame it
/// was fitted in), so `normal . p + offset` is the signed height of `p` above the plane and
/// `offset` is the height of the frame's origin above the plane (for a ground plane in the
/// sensor frame: the sensor height).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Plane {
    /// Unit normal, pointing up.
    pub normal: [f32; 3],
    /// Offset: signed height of the origin above the plane, metres.
    pub offset: f32,
}

impl Plane {
    /// The horizontal plane at height `z0` (`z = z0`).
    pub fn horizontal(z0: f32) -> Self {
        Self {
            normal: [0.0, 0.0, 1.0],
            offset: -z0,
        }
    }

    /// Signed height of `p` above the plane, metres.
    #[inline]
    pub fn height(&self, p: [f32; 3]) -> f32 {
        self.normal[0] * p[0] + self.normal[1] * p[1] + self.normal[2] * p[2] + self.offset
    }

    /// The plane's z at `(x, y)` (`None` for a vertical plane).
    #[inline]
    pub fn z_at(&self, x: f32, y: f32) -> Option<f32> {
        (self.normal[2].abs() > 1e-6)
            .then(|| -(self.normal[0] * x + self.normal[1] * y + self.offset) / self.normal[2])
    }

    /// Angle between the normal and +z, degrees.
    pub fn tilt_deg(&self) -> f32 {
        self.normal[2].clamp(-1.0, 1.0).acos().to_degrees()
    }

    /// The plane through three points, `None` when they are (nearly) collinear.
    pub fn through(a: [f32; 3], b: [f32; 3], c: [f32; 3]) -> Option<Self> {
        let u = Vector3::new(b[0] - a[0], b[1] - a[1], b[2] - a[2]);
        let v = Vector3::new(c[0] - a[0], c[1] - a[1], c[2] - a[2]);
        let mut n = u.cross(&v);
        let len = n.norm();
        if len < 1e-6 {
            return None;
        }
        n /= len;
        if n.z < 0.0 {
            n = -n;
        }
        let offset = -(n.x * a[0] + n.y * a[1] + n.z * a[2]);
        Some(Self {
            normal: [n.x, n.y, n.z],
            offset,
        })
    }
}

/// Accumulated first and second moments of a point set, for PCA plane fits.
#[derive(Debug, Clone, Copy, Default)]
pub struct Moments {
    n: f64,
    s: [f64; 3],
    ss: [f64; 6],
}

impl Moments {
    /// Add one point.
    #[inline]
    pub fn add(&mut self, p: [f32; 3]) {
        let (x, y, z) = (p[0] as f64, p[1] as f64, p[2] as f64);
        self.n += 1.0;
        self.s[0] += x;
        self.s[1] += y;
        self.s[2] += z;
        self.ss[0] += x * x;
        self.ss[1] += x * y;
        self.ss[2] += x * z;
        self.ss[3] += y * y;
        self.ss[4] += y * z;
        self.ss[5] += z * z;
    }

    /// Number of points added.
    pub fn count(&self) -> usize {
        self.n as usize
    }

    /// The least-squares plane (normal = eigenvector of the smallest covariance eigenvalue)
    /// and the standard deviation of the points along its normal, metres. `None` under 3 points.
    pub fn fit(&self) -> Option<(Plane, f32)> {
        if self.n < 3.0 {
            return None;
        }
        let n = self.n;
        let m = [self.s[0] / n, self.s[1] / n, self.s[2] / n];
        let c = |k: usize, a: usize, b: usize| self.ss[k] / n - m[a] * m[b];
        let cov = Matrix3::new(
            c(0, 0, 0),
            c(1, 0, 1),
            c(2, 0, 2),
            c(1, 0, 1),
            c(3, 1, 1),
            c(4, 1, 2),
            c(2, 0, 2),
            c(4, 1, 2),
            c(5, 2, 2),
        );
        let eig = SymmetricEigen::new(cov);
        let (k, _) = eig
            .eigenvalues
            .iter()
            .enumerate()
            .fold(
                (0, f64::INFINITY),
                |acc, (i, &v)| {
                    if v < acc.1 {
                        (i, v)
                    } else {
                        acc
                    }
                },
            );
        let mut nv: Vector3<f64> = eig.eigenvectors.column(k).into();
        if nv.z < 0.0 {
            nv = -nv;
        }
        let offset = -(nv.x * m[0] + nv.y * m[1] + nv.z * m[2]);
        let std = eig.eigenvalues[k].max(0.0).sqrt();
        Some((
            Plane {
                normal: [nv.x as f32, nv.y as f32, nv.z as f32],
                offset: offset as f32,
            },
            std as f32,
        ))
    }
}

/// RANSAC over `pts`: the plane through 3 random points with the most points within
/// `inlier_m`, among planes tilted at most `max_tilt_deg` from +z. Seeded; `None` when no
/// sample gives a valid plane.
pub fn ransac(
    pts: &[[f32; 3]],
    inlier_m: f32,
    max_tilt_deg: f32,
    iterations: u32,
    seed: u64,
) -> Option<(Plane, usize)> {
    if pts.len() < 3 {
        return None;
    }
    let min_nz = max_tilt_deg.to_radians().cos();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut best: Option<(Plane, usize)> = None;
    for _ in 0..iterations {
        let a = rng.gen_range(0..pts.len());
        let b = rng.gen_range(0..pts.len());
        let c = rng.gen_range(0..pts.len());
        if a == b || b == c || a == c {
            continue;
        }
        let Some(pl) = Plane::through(pts[a], pts[b], pts[c]) else {
            continue;
        };
        if pl.normal[2] < min_nz {
            continue;
        }
        let count = pts
            .iter()
            .filter(|&&p| pl.height(p).abs() < inlier_m)
            .count();
        if best.is_none_or(|(_, n)| count > n) {
            best = Some((pl, count));
        }
    }
    best
}

/// Result of one bin's ground fit.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BinFit {
    /// The fitted plane (levelled frame).
    pub plane: Plane,
    /// Points within the inlier distance of the plane.
    pub inliers: u32,
    /// Standard deviation of the inliers along the normal, metres.
    pub flatness_m: f32,
}

/// Settings of [`fit_ground_plane`], derived from the params of the plane step.
#[derive(Debug, Clone, Copy)]
pub struct FitSettings {
    /// Number of lowest points averaged for the seed height.
    pub lowest_points: usize,
    /// Seed margin above the lowest-points mean, metres.
    pub seed_margin_m: f32,
    /// Points below this z are ignored, metres.
    pub floor_z: f32,
    /// Inlier distance, metres.
    pub inlier_m: f32,
    /// RANSAC iterations.
    pub ransac_iterations: u32,
    /// PCA refinements.
    pub pca_iterations: u32,
    /// Largest tilt of a RANSAC sample, degrees.
    pub max_tilt_deg: f32,
    /// RANSAC seed of this bin.
    pub seed: u64,
}

/// Fit the ground plane of one bin from its points `pts` (levelled frame): seeds are the
/// points below the mean of the lowest `lowest_points` plus a margin (points below `floor_z`
/// are ignored so below-ground noise cannot pull the plane down), RANSAC over the seeds, then
/// PCA over the inliers among all points, repeated. `scratch` is reused between bins.
pub fn fit_ground_plane(
    pts: &[[f32; 3]],
    s: &FitSettings,
    scratch: &mut Vec<f32>,
    seeds: &mut Vec<[f32; 3]>,
) -> Option<BinFit> {
    scratch.clear();
    scratch.extend(pts.iter().map(|p| p[2]).filter(|&z| z >= s.floor_z));
    if scratch.len() < 3 {
        return None;
    }
    let k = s.lowest_points.min(scratch.len());
    if k < scratch.len() {
        scratch.select_nth_unstable_by(k - 1, |a, b| a.total_cmp(b));
    }
    let low_mean = scratch[..k].iter().sum::<f32>() / k as f32;
    let thr = low_mean + s.seed_margin_m;
    seeds.clear();
    seeds.extend(
        pts.iter()
            .copied()
            .filter(|p| p[2] >= s.floor_z && p[2] < thr),
    );
    if seeds.len() < 3 {
        return None;
    }
    // RANSAC scores hypotheses on at most RANSAC_POINTS seeds (evenly strided).
    const RANSAC_POINTS: usize = 32;
    let stride = seeds.len().div_ceil(RANSAC_POINTS);
    let sub_len = seeds.len().div_ceil(stride);
    for k in 0..sub_len {
        seeds.swap(k, k * stride);
    }
    let mut plane = match ransac(
        &seeds[..sub_len],
        s.inlier_m,
        s.max_tilt_deg,
        s.ransac_iterations,
        s.seed,
    ) {
        Some((pl, _)) => pl,
        None => {
            let mut m = Moments::default();
            seeds.iter().for_each(|&p| m.add(p));
            m.fit()?.0
        }
    };
    let mut flat = 0.0;
    let mut inliers = 0;
    for _ in 0..s.pca_iterations.max(1) {
        let mut m = Moments::default();
        for &p in pts {
            if p[2] >= s.floor_z && plane.height(p).abs() < s.inlier_m {
                m.add(p);
            }
        }
        inliers = m.count();
        match m.fit() {
            Some((pl, f)) => {
                plane = pl;
                flat = f;
            }
            None => break,
        }
    }
    Some(BinFit {
        plane,
        inliers: inliers as u32,
        flatness_m: flat,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tilted_cloud(
        seed: u64,
        n: usize,
        normal: [f32; 3],
        offset: f32,
        noise: f32,
    ) -> Vec<[f32; 3]> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let nn = Vector3::new(normal[0], normal[1], normal[2]).normalize();
        (0..n)
            .map(|_| {
                let x: f32 = rng.gen_range(5.0..10.0);
                let y: f32 = rng.gen_range(-2.0..2.0);
                let z = -(nn.x * x + nn.y * y + offset) / nn.z + rng.gen_range(-noise..noise);
                [x, y, z]
            })
            .collect()
    }

    fn angle_deg(a: [f32; 3], b: Vector3<f32>) -> f32 {
        let a = Vector3::new(a[0], a[1], a[2]);
        (a.dot(&b.normalize()) / a.norm())
            .clamp(-1.0, 1.0)
            .acos()
            .to_degrees()
    }

    #[test]
    fn pca_plane_within_one_degree() {
        let n = [0.1, -0.05, 1.0];
        let pts = tilted_cloud(3, 400, n, 1.7, 0.02);
        let mut m = Moments::default();
        pts.iter().for_each(|&p| m.add(p));
        let (pl, flat) = m.fit().unwrap();
        assert!(angle_deg(pl.normal, Vector3::new(n[0], n[1], n[2])) < 1.0);
        // Uniform noise in +-0.02 has std 0.02/sqrt(3) = 0.0115 along z.
        assert!((flat - 0.0115).abs() < 0.003, "flatness {flat}");
        assert!(
            (pl.z_at(0.0, 0.0).unwrap() + 1.7 / Vector3::new(n[0], n[1], n[2]).normalize().z).abs()
                < 0.05
        );
    }

    #[test]
    fn ground_fit_ignores_objects_and_points_below() {
        // A 3 degree slope, with a box (car) on it and reflections 1-2 m below it.
        let n = [-(3f32.to_radians().sin()), 0.0, 3f32.to_radians().cos()];
        let mut pts = tilted_cloud(5, 500, n, 1.73, 0.015);
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        for _ in 0..300 {
            pts.push([
                rng.gen_range(6.0..8.0),
                rng.gen_range(-1.0..1.0),
                rng.gen_range(-1.2..0.0),
            ]);
        }
        for _ in 0..15 {
            pts.push([
                rng.gen_range(5.0..10.0),
                rng.gen_range(-2.0..2.0),
                rng.gen_range(-4.0..-3.0),
            ]);
        }
        let s = FitSettings {
            lowest_points: 20,
            seed_margin_m: 0.3,
            floor_z: -2.8,
            inlier_m: 0.15,
            ransac_iterations: 32,
            pca_iterations: 3,
            max_tilt_deg: 25.0,
            seed: 1,
        };
        let fit = fit_ground_plane(&pts, &s, &mut Vec::new(), &mut Vec::new()).unwrap();
        assert!(
            angle_deg(fit.plane.normal, Vector3::new(n[0], n[1], n[2])) < 1.0,
            "{:?}",
            fit.plane
        );
        assert!(fit.inliers >= 480, "inliers {}", fit.inliers);
    }

    #[test]
    fn ransac_rejects_outliers() {
        let mut pts = tilted_cloud(11, 200, [0.0, 0.0, 1.0], 1.0, 0.01);
        let mut rng = ChaCha8Rng::seed_from_u64(12);
        for _ in 0..100 {
            pts.push([
                rng.gen_range(5.0..10.0),
                rng.gen_range(-2.0..2.0),
                rng.gen_range(-3.0..3.0),
            ]);
        }
        let (pl, n) = ransac(&pts, 0.05, 30.0, 100, 4).unwrap();
        assert!(pl.tilt_deg() < 1.0);
        assert!(n >= 200);
    }
}
