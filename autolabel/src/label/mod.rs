//! The classical road labeller: per point of a lidar scan, road (40), ground that is not road
//! (49), not ground (99) or unknown (0), in SemanticKITTI ids.
//!
//! Steps, one module each:
//! 1. [`preprocess`]: range limits, ego box, non-finite points (label 0), levelling by the
//!    [`mount`] (given, or estimated from the scan).
//! 2. [`zones`]: coarse concentric zones and a fine polar grid sized for the sensor's rings.
//! 3. [`plane`] + [`gates`]: per coarse bin a robust plane (lowest-point seeds, RANSAC, PCA),
//!    gated on uprightness, elevation and flatness; points near the bin's plane (or the nearest
//!    inner accepted plane) are ground candidates.
//! 4. [`roughness`]: per fine cell, ground height, spread and intensity of the candidates.
//! 5. [`region_grow`]: ground = cells connected to the vehicle's ground by bounded steps.
//! 6. [`curbs`]: road = smooth ground connected to the vehicle's own lane, bounded by curbs,
//!    rough ground and (with intensity) other surfaces.
//! 7. [`surface`]: a road surface (a quadratic plus a longitudinal profile) fitted from below
//!    to that road; the road is grown again relative to it (grades, camber and grade changes
//!    followed at any range, empty cells between far rings crossed, nothing more than
//!    `curbs.surface_above_m` above it, and without intensity no cell raised above nearby
//!    smooth ground: [`curbs::raised_cells`]).
//! 8. Per point: ground near its cell's ground height; road when within `curbs.point_above_m`
//!    of the road height of its cell or a road neighbour; smooth far ground the road did not
//!    reach (beyond `curbs.confident_range_m`) unknown, other ground otherwise.
//!
//! [`Labeller`] holds validated params and the grids and is reused across scans (it is
//! `Sync`: label frames in parallel with one labeller).

pub mod curbs;
pub mod eval;
pub mod gates;
pub mod mount;
pub mod params;
pub mod plane;
pub mod preprocess;
pub mod presets;
pub mod region_grow;
pub mod roughness;
pub mod surface;
pub mod tune;
pub mod zones;

pub use eval::{Confusion, Scores};
pub use mount::Mount;
pub use params::{LabelError, LabelParams};
pub use plane::Plane;

use crate::classes::{NOT_GROUND, OTHER_GROUND, ROAD, UNKNOWN};
use crate::PointCloud;
use gates::Gate;
use plane::{fit_ground_plane, FitSettings};
use serde::{Deserialize, Serialize};
use std::time::Instant;
use zones::{azimuth, Buckets, CoarseZones, FineGrid};

/// One coarse bin's plane, as exposed in the results.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BinPlane {
    /// Bin id (zones inner to outer, ring-major, then sector).
    pub bin: u32,
    /// The plane in the **levelled** frame (see [`mount`]): `normal` up, `normal . p + offset`
    /// is the height of `p` above it.
    pub plane: Plane,
    /// Inliers of the fit.
    pub inliers: u32,
    /// Standard deviation of the inliers along the normal, metres.
    pub flatness_m: f32,
    /// Outcome of the gates.
    pub gate: Gate,
}

/// Counts and timings of one labelled scan.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct LabelStats {
    /// Points in the scan.
    pub points: usize,
    /// Points labelled road (40).
    pub road: usize,
    /// Points labelled ground that is not road (49).
    pub other_ground: usize,
    /// Points labelled not ground (99).
    pub not_ground: usize,
    /// Points labelled unknown (0): not finite, outside the range limits, in the ego box, or
    /// below the ground.
    pub unknown: usize,
    /// Coarse bins with points.
    pub bins_fitted: usize,
    /// Coarse bins whose plane passed the gates.
    pub bins_ground: usize,
    /// Fine cells grown as ground.
    pub ground_cells: usize,
    /// Fine cells grown as road.
    pub road_cells: usize,
    /// Fine cells on the road's border with a curb-sized step between road and ground.
    pub curb_cells: usize,
    /// Whether intensity was used.
    pub used_intensity: bool,
    /// Time spent levelling (including mount estimation), milliseconds.
    pub ms_preprocess: f64,
    /// Time spent on plane fits and gates, milliseconds.
    pub ms_planes: f64,
    /// Time spent on cells and ground growing, milliseconds.
    pub ms_ground: f64,
    /// Time spent on curbs and the road, milliseconds.
    pub ms_road: f64,
    /// Total time, milliseconds.
    pub ms_total: f64,
}

/// The labels of one scan, with the fitted model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LabelResult {
    /// One SemanticKITTI class id per input point, input order: 40, 49, 99 or 0.
    pub labels: Vec<u16>,
    /// The mount used (given or estimated).
    pub mount: Mount,
    /// Planes of the coarse bins that had points.
    pub planes: Vec<BinPlane>,
    /// Counts and timings.
    pub stats: LabelStats,
}

/// Intermediate state of one labelled scan, for inspection.
#[derive(Debug, Clone)]
pub struct Inspection {
    /// Fine cell of each point (`u32::MAX`: none).
    pub cell: Vec<u32>,
    /// Levelled height of each point, metres.
    pub z: Vec<f32>,
    /// Statistics of each fine cell.
    pub cells: Vec<roughness::CellStats>,
    /// Cells grown as ground.
    pub ground: Vec<bool>,
    /// Cells grown as road.
    pub road: Vec<bool>,
    /// Cells next to a curb-sized step.
    pub curb: Vec<bool>,
}

/// The labeller: validated params plus the grids derived from them.
#[derive(Debug, Clone)]
pub struct Labeller {
    params: LabelParams,
    coarse: CoarseZones,
    fine: FineGrid,
    centres: Vec<[f32; 2]>,
    /// Azimuth (radians) and range (metres) of each coarse bin centre.
    bin_centre: Vec<(f32, f32)>,
    /// For each coarse bin the bin one ring further in at the same azimuth (`u32::MAX` none).
    bin_inner: Vec<u32>,
    /// Coarse bin of each fine cell (the bin holding the cell's centre): a point's bin is
    /// its cell's, with no second search per point.
    cell_bin: Vec<u32>,
}

/// Per-thread buffers reused between scans (no page faults on fresh allocations per scan).
#[derive(Default)]
struct Scratch {
    f: [Vec<f32>; 5],
    b: [Vec<bool>; 4],
    u: [Vec<u32>; 2],
    cells: Vec<roughness::CellStats>,
    cell_b: [Vec<bool>; 3],
    cell_f: Vec<f32>,
}

thread_local! {
    static SCRATCH: std::cell::RefCell<Scratch> = std::cell::RefCell::new(Scratch::default());
}

fn filled<T: Clone>(mut v: Vec<T>, n: usize, x: T) -> Vec<T> {
    v.clear();
    v.resize(n, x);
    v
}

fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

impl Labeller {
    /// Validate the params and build the grids.
    pub fn new(params: LabelParams) -> Result<Self, LabelError> {
        params.validate()?;
        let coarse = CoarseZones::new(&params);
        let fine = FineGrid::new(&params);
        let centres = (0..fine.n_cells())
            .map(|c| fine.centre_xy(c))
            .map(|(x, y)| [x, y])
            .collect();
        let mut bin_centre = vec![(0.0, 0.0); coarse.n_bins];
        let mut bin_inner = vec![u32::MAX; coarse.n_bins];
        for k in 0..coarse.inner.len() {
            let w = (coarse.outer[k] - coarse.inner[k]) / coarse.rings[k] as f32;
            for ring in 0..coarse.rings[k] {
                for s in 0..coarse.sectors[k] {
                    let b = (coarse.offset[k] + ring * coarse.sectors[k] + s) as usize;
                    let az = (s as f32 + 0.5) * std::f32::consts::TAU / coarse.sectors[k] as f32;
                    let r = coarse.inner[k] + w * (ring as f32 + 0.5);
                    bin_centre[b] = (az, r);
                    let r_in = r - w;
                    if r_in > coarse.inner[0] {
                        bin_inner[b] = coarse.bin(r_in, az);
                    }
                }
            }
        }
        let ns = fine.sectors as usize;
        let cell_bin = (0..fine.n_cells())
            .map(|c| {
                let a = (c % ns) as f32 + 0.5;
                coarse.bin(
                    fine.centre_range(c / ns),
                    a * std::f32::consts::TAU / ns as f32,
                )
            })
            .collect();
        Ok(Self {
            params,
            coarse,
            fine,
            centres,
            bin_centre,
            bin_inner,
            cell_bin,
        })
    }

    /// The validated params.
    pub fn params(&self) -> &LabelParams {
        &self.params
    }

    /// Label one scan.
    pub fn label(&self, cloud: &PointCloud) -> Result<LabelResult, LabelError> {
        self.run(cloud, false).map(|(r, _)| r)
    }

    /// Label one scan and return the fine grid's intermediate state too (for inspection
    /// and tests).
    pub fn inspect(&self, cloud: &PointCloud) -> Result<(LabelResult, Inspection), LabelError> {
        self.run(cloud, true)
            .map(|(r, i)| (r, i.unwrap_or_else(empty_inspection)))
    }

    /// The fine grid in use.
    pub fn grid(&self) -> &FineGrid {
        &self.fine
    }

    fn run(
        &self,
        cloud: &PointCloud,
        inspect: bool,
    ) -> Result<(LabelResult, Option<Inspection>), LabelError> {
        if !cloud.is_consistent() {
            return Err(LabelError::BadCloud(format!(
                "fields of different lengths (x has {} values, y {}, z {})",
                cloud.x.len(),
                cloud.y.len(),
                cloud.z.len()
            )));
        }
        let p = &self.params;
        let t0 = Instant::now();
        let n = cloud.len();
        let mount = if p.mount.estimate {
            mount::estimate(cloud, &p.preprocess, &p.mount)
                .unwrap_or_else(|| Mount::given(&p.mount))
        } else {
            Mount::given(&p.mount)
        };
        // Levelled coordinates, then the coarse bin and fine cell of each point.
        let mut sc = SCRATCH.with(|s| std::mem::take(&mut *s.borrow_mut()));
        let [f0, f1, f2, f3, f4] = std::mem::take(&mut sc.f);
        let [b0, b1, b2, _] = std::mem::take(&mut sc.b);
        let [u0, u1] = std::mem::take(&mut sc.u);
        let (mut lx, mut ly, mut lz) = (
            filled(f0, n, 0f32),
            filled(f1, n, 0f32),
            filled(f2, n, 0f32),
        );
        let mut bin = filled(u0, n, u32::MAX);
        let mut cell = filled(u1, n, u32::MAX);
        let m = mount.rotation();
        let h0 = mount.height_m;
        let mut valid = filled(b0, n, false);
        // Second moments of the horizontal positions (for the grid's yaw, see below).
        let (mut sxx, mut sxy, mut syy) = (0f64, 0f64, 0f64);
        for i in 0..n {
            let (x, y, z) = (cloud.x[i], cloud.y[i], cloud.z[i]);
            if !preprocess::keep(&p.preprocess, x, y, z) {
                continue;
            }
            let px = m[0][0] * x + m[0][1] * y + m[0][2] * z;
            let py = m[1][0] * x + m[1][1] * y + m[1][2] * z;
            lx[i] = px;
            ly[i] = py;
            lz[i] = m[2][0] * x + m[2][1] * y + m[2][2] * z + h0;
            valid[i] = true;
            if mount.estimated {
                sxx += (px * px) as f64;
                sxy += (px * py) as f64;
                syy += (py * py) as f64;
            }
        }
        // With an estimated mount the levelling rotation's yaw is a convention that a tilted
        // copy of the scan would not reproduce exactly (it differs at second order in the
        // tilt); the grid's azimuth origin is then taken from the data (the principal axis of
        // the points' horizontal positions), which any levelled copy of the scan shares.
        let yaw = if mount.estimated {
            (0.5 * (2.0 * sxy).atan2(sxx - syy)) as f32
        } else {
            0.0
        };
        // Range and grid azimuth of every point (branch-free: vectorised), then cells and bins.
        let mut rr = filled(f3, n, 0f32);
        let mut az = filled(f4, n, 0f32);
        for ((r, a), (&px, &py)) in rr
            .iter_mut()
            .zip(az.iter_mut())
            .zip(lx.iter().zip(ly.iter()))
        {
            *r = (px * px + py * py).sqrt();
            let t = azimuth(py, px) - yaw;
            *a = if t < 0.0 {
                t + std::f32::consts::TAU
            } else {
                t
            };
        }
        for i in 0..n {
            if !valid[i] {
                continue;
            }
            let a = if az[i] >= std::f32::consts::TAU {
                az[i] - std::f32::consts::TAU
            } else {
                az[i]
            };
            let c = self.fine.cell(rr[i], a);
            if c != u32::MAX {
                cell[i] = c;
                bin[i] = self.cell_bin[c as usize];
            }
        }
        let ms_pre = ms(t0);

        // Plane fits and gates per coarse bin.
        let t1 = Instant::now();
        let buckets = Buckets::build(&bin, self.coarse.n_bins);
        let mut planes = Vec::new();
        // Ground candidates: near their bin's plane (or the inner fallback); below: under it.
        let cand_above = p.grow.point_above_m + p.curbs.max_step_m;
        let mut cand = filled(b1, n, false);
        let mut below = filled(b2, n, false);
        let mut bin_plane: Vec<Plane> = vec![Plane::horizontal(0.0); self.coarse.n_bins];
        let mut pts: Vec<[f32; 3]> = Vec::new();
        let (mut scratch, mut seeds) = (Vec::new(), Vec::new());
        let mut bins_ground = 0;
        for b in 0..self.coarse.n_bins {
            let idx = buckets.get(b);
            let (az, rc) = self.bin_centre[b];
            let inner = self.bin_inner[b];
            let fallback = if inner == u32::MAX {
                Plane::horizontal(0.0)
            } else {
                bin_plane[inner as usize]
            };
            bin_plane[b] = fallback;
            if idx.is_empty() {
                continue;
            }
            pts.clear();
            pts.extend(
                idx.iter()
                    .map(|&i| [lx[i as usize], ly[i as usize], lz[i as usize]]),
            );
            let settings = FitSettings {
                lowest_points: p.plane.lowest_points as usize,
                seed_margin_m: p.plane.seed_margin_m,
                floor_z: -(p.plane.below_ground_m + p.gates.elevation_per_m * rc),
                inlier_m: p.plane.inlier_m,
                ransac_iterations: p.plane.ransac_iterations,
                pca_iterations: p.plane.pca_iterations,
                max_tilt_deg: p.gates.max_tilt_deg,
                seed: p.plane.seed ^ (b as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15),
            };
            let fit = fit_ground_plane(&pts, &settings, &mut scratch, &mut seeds);
            let gate = gates::check(fit.as_ref(), rc, az + yaw, &p.gates);
            if let Some(f) = fit {
                if gate == Gate::Ground {
                    bin_plane[b] = f.plane;
                    bins_ground += 1;
                }
                planes.push(BinPlane {
                    bin: b as u32,
                    plane: f.plane,
                    inliers: f.inliers,
                    flatness_m: f.flatness_m,
                    gate,
                });
            }
            let pl = bin_plane[b];
            for (&i, &q) in idx.iter().zip(&pts) {
                let h = pl.height(q);
                if h < -p.grow.point_below_m {
                    below[i as usize] = true;
                } else if h <= cand_above {
                    cand[i as usize] = true;
                }
            }
        }
        let ms_planes = ms(t1);

        // Cells and ground growing.
        let t2 = Instant::now();
        let use_i = p.roughness.use_intensity && cloud.intensity.is_some();
        let inten = if use_i {
            cloud.intensity.as_deref()
        } else {
            None
        };
        let mut stats = std::mem::take(&mut sc.cells);
        roughness::cell_stats(
            self.fine.n_cells(),
            &cell,
            &cand,
            &lz,
            inten,
            p.grow.point_above_m,
            &mut stats,
        );
        let [cb0, cb1, cb2] = std::mem::take(&mut sc.cell_b);
        let mut ground = cb0;
        region_grow::grow_ground(&self.fine, &self.centres, &stats, &p.grow, &mut ground);
        let ms_ground = ms(t2);

        // Road.
        let t3 = Instant::now();
        let mut road = cb1;
        let seeds = curbs::seed_cells(&self.centres, &stats, &ground, &p.curbs, &p.roughness, yaw);
        // The seed road's intensity: median and spread of its ground points' intensities.
        let intensity_ref = match inten {
            Some(it) => {
                let mut v: Vec<f32> = (0..n)
                    .filter(|&i| {
                        let c = cell[i];
                        c != u32::MAX
                            && seeds[c as usize]
                            && cand[i]
                            && lz[i] - stats[c as usize].min_z <= p.grow.point_above_m
                    })
                    .map(|i| it[i])
                    .collect();
                curbs::robust_stats(&mut v)
            }
            None => None,
        };
        // The road growth: first bare, then bounded by the surface fitted to its result.
        let grow =
            |surface: Option<&surface::Surface>, raised: Option<&[bool]>, road: &mut Vec<bool>| {
                curbs::grow_road(
                    &self.fine,
                    &self.centres,
                    &stats,
                    &ground,
                    &seeds,
                    &p.curbs,
                    &p.roughness,
                    intensity_ref,
                    surface,
                    raised,
                    road,
                )
            };
        grow(None, None, &mut road);
        let raised = (p.curbs.raised_radius_m > 0.0 && (!use_i || p.curbs.raised_with_intensity))
            .then(|| {
                let mut r = Vec::new();
                curbs::raised_cells(
                    &self.fine,
                    &stats,
                    &ground,
                    &p.roughness,
                    p.curbs.raised_radius_m,
                    p.curbs.raised_step_m,
                    &mut r,
                );
                r
            });
        let surf = (p.curbs.surface_above_m > 0.0)
            .then(|| {
                surface::fit(
                    &self.centres,
                    &stats,
                    &road,
                    &seeds,
                    p.curbs.surface_above_m,
                    p.curbs.surface_iterations,
                    (p.curbs.surface_profile_m > 0.0).then_some(surface::Profile {
                        step_m: p.curbs.surface_profile_m,
                        strip_m: p.curbs.seed_lateral_m,
                    }),
                )
            })
            .flatten();
        if let Some(sf) = &surf {
            grow(Some(sf), raised.as_deref(), &mut road);
        }
        let mut curb = cb2;
        curbs::curb_cells(
            &self.fine,
            &self.centres,
            &stats,
            &ground,
            &road,
            &p.curbs,
            &mut curb,
        );
        // Road height seen from each cell: its own (road cells) or a road neighbour's.
        let mut road_h = filled(
            std::mem::take(&mut sc.cell_f),
            self.fine.n_cells(),
            f32::NAN,
        );
        let mut nb = [0usize; 8];
        for c in 0..self.fine.n_cells() {
            if !ground[c] {
                continue;
            }
            if road[c] {
                road_h[c] = stats[c].mean_z;
            } else {
                let k = region_grow::neighbours(&self.fine, c, &mut nb);
                let mut best = f32::NAN;
                for &m in &nb[..k] {
                    if road[m] && (best.is_nan() || stats[m].mean_z < best) {
                        best = stats[m].mean_z;
                    }
                }
                road_h[c] = best;
            }
        }
        // Far ground the road did not reach, yet smooth and not raised or a curb: at that range
        // the growth (sparse rings, shadows, a surface fitted nearer) is no evidence that it is
        // not road, so it is unknown rather than other ground (the trainer ignores unknown
        // points; other ground would teach the far road as not road).
        let far2 = p.curbs.confident_range_m * p.curbs.confident_range_m;
        let unsure = |c: usize| {
            let [x, y] = self.centres[c];
            x * x + y * y > far2
                && !road[c]
                && !curb[c]
                && !curbs::is_rough(&stats[c], &p.roughness)
                && !raised.as_ref().is_some_and(|r| r[c])
        };
        let mut labels = vec![UNKNOWN; n];
        let mut st = LabelStats {
            points: n,
            used_intensity: use_i,
            ..Default::default()
        };
        for i in 0..n {
            let c = cell[i];
            if c == u32::MAX || below[i] {
                continue;
            }
            let c = c as usize;
            let s = &stats[c];
            // In a cell that also holds something tall (a wall, a car's side, a trunk), only
            // the points close to the cell's ground are ground.
            let above = if s.max_all - s.min_z > p.grow.obstacle_height_m {
                p.grow.obstacle_point_above_m
            } else {
                p.grow.point_above_m
            };
            let is_ground = cand[i] && ground[c] && lz[i] - s.min_z <= above;
            labels[i] = if !is_ground {
                NOT_GROUND
            } else if (lz[i] - road_h[c]) <= p.curbs.point_above_m {
                ROAD
            } else if unsure(c) {
                UNKNOWN
            } else {
                OTHER_GROUND
            };
        }
        for &l in &labels {
            match l {
                ROAD => st.road += 1,
                OTHER_GROUND => st.other_ground += 1,
                NOT_GROUND => st.not_ground += 1,
                _ => st.unknown += 1,
            }
        }
        st.bins_fitted = planes.len();
        st.bins_ground = bins_ground;
        st.ground_cells = ground.iter().filter(|&&g| g).count();
        st.road_cells = road.iter().filter(|&&g| g).count();
        st.curb_cells = curb.iter().filter(|&&g| g).count();
        st.ms_preprocess = ms_pre;
        st.ms_planes = ms_planes;
        st.ms_ground = ms_ground;
        st.ms_road = ms(t3);
        st.ms_total = ms(t0);
        let insp = inspect.then(|| Inspection {
            cell: cell.clone(),
            z: lz.clone(),
            cells: stats.clone(),
            ground: ground.clone(),
            road: road.clone(),
            curb: curb.clone(),
        });
        sc.f = [lx, ly, lz, rr, az];
        sc.b = [valid, cand, below, Vec::new()];
        sc.u = [bin, cell];
        sc.cells = stats;
        sc.cell_b = [ground, road, curb];
        sc.cell_f = road_h;
        SCRATCH.with(|s| *s.borrow_mut() = sc);
        Ok((
            LabelResult {
                labels,
                mount,
                planes,
                stats: st,
            },
            insp,
        ))
    }
}

fn empty_inspection() -> Inspection {
    Inspection {
        cell: Vec::new(),
        z: Vec::new(),
        cells: Vec::new(),
        ground: Vec::new(),
        road: Vec::new(),
        curb: Vec::new(),
    }
}

/// Label one scan with these params (validates them; for many scans build a [`Labeller`]).
pub fn label_cloud(cloud: &PointCloud, params: &LabelParams) -> Result<LabelResult, LabelError> {
    Labeller::new(params.clone())?.label(cloud)
}
