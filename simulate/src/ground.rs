//! The ground as an analytic height field: road surface (asphalt with lane markings, or
//! gravel) with camber and one or more lanes each way, shoulders, parking bays flush with the
//! road, curbs of several kinds (normal, low, lowered, none; driveways) and sidewalks, or terrain flush
//! with the road edge, crossing roads, and rough terrain.
//! [`Ground::sample`] gives the height, class and material at any `(x, y)`;
//! [`Ground::cast`] intersects a ray with it by marching and bisection.

use autolabel::classes;
use rand::Rng;

use crate::driveway::Driveway;
use crate::noise;
use crate::params::{RoadParams, RoadSurface};
use crate::route::{RoadCoord, Route};

/// Surface materials of the ground (they set colour, texture and lidar reflectivity).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GroundMaterial {
    /// Road asphalt.
    Asphalt,
    /// White road paint.
    Paint,
    /// Asphalt of a parking bay (a lighter, patched surface).
    ParkingAsphalt,
    /// Concrete paving of sidewalks and curbs.
    Concrete,
    /// Grass and soil.
    Grass,
    /// Gravel or dirt of an unpaved track.
    Gravel,
}

/// The ground at one `(x, y)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GroundSample {
    /// Height, metres (world frame).
    pub z: f64,
    /// SemanticKITTI class.
    pub class: u16,
    /// Material.
    pub material: GroundMaterial,
}

/// One side (left or right) of a 40 m block of the main road.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SideBlock {
    /// Curb height at the block's start, metres.
    pub curb: f64,
    /// Sidewalk width at the block's start, metres.
    pub sidewalk: f64,
    /// A parking bay runs along this block (from 3 m after its start to 3 m before its end).
    pub parking: bool,
}

/// A straight road crossing the main road at right angles.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Crossing {
    /// Where it crosses the main road's centreline, metres along the main road.
    pub s: f64,
    /// Crossing point on the main centreline (world x, y), metres.
    pub origin: [f64; 2],
    /// Unit direction of the main road at the crossing.
    pub main_dir: [f64; 2],
    /// Half width of the crossing road's carriageway, metres.
    pub half_width: f64,
    /// Length of each arm from the main centreline, metres.
    pub length: f64,
    /// Sidewalk width of the crossing road, metres (its curb is the main road's on that side).
    pub sidewalk: f64,
}

/// The ground of a scene.
#[derive(Debug, Clone)]
pub struct Ground {
    /// The main road's centreline.
    pub route: Route,
    /// Side layout per 40 m block: `blocks[k][0]` right side, `blocks[k][1]` left side.
    pub blocks: Vec<[SideBlock; 2]>,
    /// Crossing roads.
    pub crossings: Vec<Crossing>,
    /// Driveways (lowered curbs), sorted by start.
    pub driveways: Vec<Driveway>,
    /// Half width of the main carriageway (lanes each way plus the shoulder), metres.
    pub half_width: f64,
    p: RoadParams,
    seed: u64,
    /// Largest ground slope magnitude assumed by the ray marcher (rise over run).
    max_slope: f64,
}

/// Bound on the height of local ground features above the smooth road profile (curb 0.25 m,
/// sidewalk cross slope, terrain noise), metres, used by the ray marcher.
const LOCAL: f64 = 0.6;

/// Block length along the road, metres.
pub const BLOCK: f64 = 40.0;

impl Ground {
    /// Lay out the ground along a route.
    /// Draws come from per-purpose streams of `seed` (one fixed set of draws per straight
    /// piece and per block), so a longer route starts with the same layout.
    pub fn generate(p: &RoadParams, route: Route, seed: u64) -> Ground {
        let rng = &mut crate::route::stream(seed, 4);
        let half_width = p.lanes as f64 * p.lane_width + p.shoulder_width;
        // Crossings: at the middle of straight pieces, with probability length / spacing.
        let mut crossings = Vec::new();
        for &(s0, s1) in &route.straights {
            let len = s1 - s0;
            let (u, sidewalk) = (
                rng.gen::<f64>(),
                rng.gen_range(p.sidewalk_width[0]..=p.sidewalk_width[1]),
            );
            if len < 36.0 || s1 > route.length() - 20.0 || s0 < 10.0 {
                continue;
            }
            if u < (len / p.intersection_spacing).min(1.0) {
                let s = 0.5 * (s0 + s1);
                let (origin, dir, _) = route.at(s);
                crossings.push(Crossing {
                    s,
                    origin,
                    main_dir: dir,
                    half_width: p.lane_width,
                    length: p.cross_road_length,
                    sidewalk,
                });
            }
        }
        let nb = (route.length() / BLOCK).ceil() as usize + 2;
        let rng = &mut crate::route::stream(seed, 5);
        let mut blocks = Vec::with_capacity(nb);
        for k in 0..nb {
            let mut side = |_: usize| {
                let s_mid = (k as f64 + 0.5) * BLOCK;
                let near_crossing = crossings
                    .iter()
                    .any(|c| (c.s - s_mid).abs() < BLOCK / 2.0 + c.half_width + c.sidewalk + 8.0);
                let curb = rng.gen_range(p.curb_height[0]..=p.curb_height[1]);
                let sidewalk = rng.gen_range(p.sidewalk_width[0]..=p.sidewalk_width[1]);
                let u = rng.gen::<f64>();
                SideBlock {
                    curb,
                    sidewalk,
                    parking: !near_crossing && u < p.parking_probability,
                }
            };
            blocks.push([side(0), side(1)]);
        }
        if !p.curb_kinds.is_empty() || p.sidewalk_probability < 1.0 {
            mix_curb_kinds(p, &mut blocks, seed);
        }
        // Slope bound: grade, dips and ramps (~0.12), camber, terrain noise (value noise of
        // wavelength 4 m and 1.5 m: slope <= 1.5 * amplitude * (1/4 + 2.7/4) * 2/3 per metre).
        let max_slope =
            p.max_grade + 0.12 + p.camber + 1.5 * p.terrain_roughness + 1.5 * p.surface_roughness;
        let driveways = crate::driveway::generate(p, route.length(), seed);
        Ground {
            route,
            blocks,
            crossings,
            driveways,
            half_width,
            p: p.clone(),
            seed,
            max_slope,
        }
    }

    /// The side layout at `s` on side `side` (0 right, 1 left), with curb height and sidewalk
    /// width interpolated linearly between block starts, and the curb lowered in driveways.
    #[inline]
    pub fn side_at(&self, s: f64, side: usize) -> (f64, f64, bool) {
        let f = (s / BLOCK).max(0.0);
        let k = (f as usize).min(self.blocks.len() - 2);
        let t = (f - k as f64).min(1.0);
        let a = self.blocks[k][side];
        let b = self.blocks[k + 1][side];
        let parking = a.parking && t * BLOCK > 3.0 && t * BLOCK < BLOCK - 3.0;
        let mut curb = a.curb + (b.curb - a.curb) * t;
        if !self.driveways.is_empty() {
            curb = crate::driveway::curb_at(&self.driveways, s, side, curb);
        }
        (curb, a.sidewalk + (b.sidewalk - a.sidewalk) * t, parking)
    }

    /// Lateral offset of the curb face on a side at `s`, metres (road edge, or the bay's outer edge).
    pub fn curb_offset(&self, s: f64, side: usize) -> f64 {
        let (_, _, parking) = self.side_at(s, side);
        self.half_width + if parking { self.p.parking_width } else { 0.0 }
    }

    /// Lateral offset of the centre of lane `lane` (0 = the outer lane) of the right-hand
    /// carriageway from the centreline, metres (positive: the left-hand carriageway's mirror).
    pub fn lane_centre(&self, lane: u32) -> f64 {
        (self.p.lanes as f64 - 0.5 - lane as f64) * self.p.lane_width
    }

    /// Road coordinates of a point.
    #[inline]
    pub fn coord(&self, x: f64, y: f64) -> RoadCoord {
        self.route.coord(x, y)
    }

    /// Lateral position across the nearest crossing road and along it, when the point lies
    /// within one of its arms: `(across, along, crossing)`.
    #[inline]
    pub fn crossing_at(&self, x: f64, y: f64) -> Option<(f64, f64, &Crossing)> {
        for c in &self.crossings {
            let (rx, ry) = (x - c.origin[0], y - c.origin[1]);
            let across = rx * c.main_dir[0] + ry * c.main_dir[1];
            if across.abs() > c.half_width + c.sidewalk + 0.5 {
                continue;
            }
            let along = c.main_dir[0] * ry - c.main_dir[1] * rx;
            if along.abs() <= c.length {
                return Some((across, along, c));
            }
        }
        None
    }

    /// Height, class and material of the ground at `(x, y)`.
    #[inline]
    pub fn sample(&self, x: f64, y: f64) -> GroundSample {
        let rc = self.coord(x, y);
        self.sample_at(x, y, &rc)
    }

    /// [`Self::sample`] with the road coordinates already known.
    pub fn sample_at(&self, x: f64, y: f64, rc: &RoadCoord) -> GroundSample {
        let p = &self.p;
        let w = self.half_width;
        let m = rc.n.abs();
        let side = (rc.n > 0.0) as usize;
        let rough = p.surface_roughness > 0.0;
        let bumps = if rough {
            p.surface_roughness * noise::fbm2(self.seed ^ 0x9a7e1, x, y, 1.5)
        } else {
            0.0
        };
        let road_z = |m: f64| {
            let z = rc.z - p.camber * m;
            if rough {
                z + bumps
            } else {
                z
            }
        };
        let cross = self.crossing_at(x, y);
        if m <= w {
            let in_cross = cross.is_some_and(|(a, _, c)| a.abs() <= c.half_width + 1.0);
            return self.carriageway(rc.s, m, in_cross, road_z(m));
        }
        let (curb, sidewalk, parking) = self.side_at(rc.s, side);
        if let Some((across, along, c)) = cross {
            let a = across.abs();
            if a <= c.half_width {
                // Crossing carriageway: flat at the main road's edge height, dashed centre line.
                let paint = a < 0.5 * p.marking_width
                    && along.abs() > w + 3.0
                    && along.abs().rem_euclid(p.dash_gap[0] + p.dash_gap[1]) < p.dash_gap[0];
                return GroundSample {
                    z: road_z(w) + if paint { 0.002 } else { 0.0 },
                    class: if paint {
                        classes::LANE_MARKING
                    } else {
                        classes::ROAD
                    },
                    material: if paint {
                        GroundMaterial::Paint
                    } else {
                        GroundMaterial::Asphalt
                    },
                };
            }
            if a <= c.half_width + c.sidewalk {
                return GroundSample {
                    z: road_z(w) + curb + 0.015 * (a - c.half_width),
                    class: classes::SIDEWALK,
                    material: GroundMaterial::Concrete,
                };
            }
        }
        let bay = if parking { p.parking_width } else { 0.0 };
        if m <= w + bay {
            return GroundSample {
                z: road_z(m),
                class: classes::PARKING,
                material: GroundMaterial::ParkingAsphalt,
            };
        }
        let c0 = w + bay;
        let edge_z = road_z(c0);
        if m <= c0 + sidewalk {
            return GroundSample {
                z: edge_z + curb + 0.015 * (m - c0),
                class: classes::SIDEWALK,
                material: GroundMaterial::Concrete,
            };
        }
        // Terrain: the sidewalk's outer height plus noise that fades in over 1 m.
        let base = edge_z + curb + 0.015 * sidewalk;
        let fade = ((m - c0 - sidewalk) / 1.0).min(1.0);
        let h = p.terrain_roughness * noise::fbm2(self.seed ^ 0x7e44, x, y, 4.0);
        GroundSample {
            z: base + fade * (h + 0.5 * p.terrain_roughness),
            class: classes::TERRAIN,
            material: GroundMaterial::Grass,
        }
    }

    /// The main carriageway at `(s, |n| = m)` with surface height `z`: asphalt with a dashed
    /// centre line, dashed lines between lanes and solid edge lines (at the lane's outer edge
    /// when there is a shoulder), no lines where a crossing road meets it; or gravel.
    fn carriageway(&self, s: f64, m: f64, in_cross: bool, z: f64) -> GroundSample {
        let p = &self.p;
        if p.surface == RoadSurface::Gravel {
            return GroundSample {
                z,
                class: classes::OTHER_GROUND,
                material: GroundMaterial::Gravel,
            };
        }
        let w = self.half_width;
        let mw = 0.5 * p.marking_width;
        let period = p.dash_gap[0] + p.dash_gap[1];
        let dash = s.rem_euclid(period) < p.dash_gap[0];
        let centre = m < mw && dash;
        let lanes_w = p.lanes as f64 * p.lane_width;
        let edge_at = if p.shoulder_width > 0.0 {
            lanes_w + mw
        } else {
            w - 0.3
        };
        let edge = (m - edge_at).abs() < mw;
        let k = (m / p.lane_width).round();
        let between_lanes = p.lanes > 1
            && k >= 1.0
            && k < p.lanes as f64
            && (m - k * p.lane_width).abs() < mw
            && dash;
        let paint = !in_cross && (centre || edge || between_lanes);
        GroundSample {
            z: z + if paint { 0.002 } else { 0.0 },
            class: if paint {
                classes::LANE_MARKING
            } else {
                classes::ROAD
            },
            material: if paint {
                GroundMaterial::Paint
            } else {
                GroundMaterial::Asphalt
            },
        }
    }

    /// Ground height at `(x, y)`, metres.
    #[inline]
    pub fn height(&self, x: f64, y: f64) -> f64 {
        self.sample(x, y).z
    }

    /// Unit surface normal at `(x, y)` by central differences over `h` metres.
    pub fn normal(&self, x: f64, y: f64, h: f64) -> [f64; 3] {
        let dzdx = (self.height(x + h, y) - self.height(x - h, y)) / (2.0 * h);
        let dzdy = (self.height(x, y + h) - self.height(x, y - h)) / (2.0 * h);
        let l = (dzdx * dzdx + dzdy * dzdy + 1.0).sqrt();
        [-dzdx / l, -dzdy / l, 1.0 / l]
    }

    /// First intersection of the ray `o + t d` (`d` unit) with the ground for `t` in
    /// `(t_min, t_max)`: the distance `t` and the sample there.
    ///
    /// Marching: from a point `g` above the ground the step is `g / (descent + 0.05)`, clamped
    /// to `[0.02 + 0.004 t, 0.5 + 0.04 t]` metres, or the provably safe
    /// `(g - 0.6) / (descent + max_slope)` when that is longer; a sign change is refined by 12 bisection
    /// steps and a final secant step (about 1 mm at 50 m). The sample returned is taken at the
    /// bracket end below the surface (within 0.3 mm of the hit).
    pub fn cast(
        &self,
        o: [f64; 3],
        d: [f64; 3],
        t_min: f64,
        t_max: f64,
    ) -> Option<(f64, GroundSample)> {
        let horiz = (d[0] * d[0] + d[1] * d[1]).sqrt();
        // A ray climbing faster than any slope never meets the ground once above it.
        let climbing = d[2] > self.max_slope * horiz;
        let descent = (-d[2]).max(0.0);
        let f = |t: f64| {
            let (x, y) = (o[0] + t * d[0], o[1] + t * d[1]);
            o[2] + t * d[2] - self.height(x, y)
        };
        let mut t0 = t_min;
        let mut g0 = f(t0);
        if g0 <= 0.0 {
            return None;
        }
        if climbing && g0 > 0.0 {
            return None;
        }
        loop {
            if t0 >= t_max {
                return None;
            }
            // Far above the ground a longer step is safe: within a horizontal distance h the
            // ground rises at most max_slope * h plus local features (curbs, sidewalks, terrain
            // noise) of at most LOCAL metres, while the ray drops descent * t.
            let safe = (g0 - LOCAL) / (descent + self.max_slope);
            let step = (g0 / (descent + 0.05))
                .clamp(0.02 + 0.004 * t0, 0.5 + 0.04 * t0)
                .max(safe);
            let t1 = (t0 + step).min(t_max);
            let g1 = f(t1);
            if g1 <= 0.0 {
                let (mut a, mut b, mut ga, mut gb) = (t0, t1, g0, g1);
                for _ in 0..12 {
                    let mid = 0.5 * (a + b);
                    let gm = f(mid);
                    if gm > 0.0 {
                        a = mid;
                        ga = gm;
                    } else {
                        b = mid;
                        gb = gm;
                    }
                }
                let t = if ga - gb > 1e-12 {
                    a + (b - a) * ga / (ga - gb)
                } else {
                    b
                };
                // Class and material from the end under the surface: at a step (a curb face)
                // that is the surface the ray enters, not the one in front of it.
                let (x, y) = (o[0] + b * d[0], o[1] + b * d[1]);
                return Some((t, self.sample(x, y)));
            }
            if t1 >= t_max {
                return None;
            }
            t0 = t1;
            g0 = g1;
            if climbing {
                return None;
            }
        }
    }
}

/// Redraw the curbs of block sides from [`RoadParams::curb_kinds`] and take away sidewalks
/// (curb and sidewalk width 0: terrain flush with the road edge) with probability
/// `1 - sidewalk_probability`. Draws come from stream 6 of `seed`, so the layout drawn before
/// (stream 5) is the same with and without curb kinds.
fn mix_curb_kinds(p: &RoadParams, blocks: &mut [[SideBlock; 2]], seed: u64) {
    let rng = &mut crate::route::stream(seed, 6);
    for block in blocks.iter_mut() {
        for side in block.iter_mut() {
            let (u, v, keep) = (rng.gen::<f64>(), rng.gen::<f64>(), rng.gen::<f64>());
            let mut acc = 0.0;
            for kind in &p.curb_kinds {
                acc += kind.probability;
                if u < acc {
                    side.curb = kind.height[0] + v * (kind.height[1] - kind.height[0]);
                    break;
                }
            }
            if keep >= p.sidewalk_probability {
                side.curb = 0.0;
                side.sidewalk = 0.0;
            }
        }
    }
}
