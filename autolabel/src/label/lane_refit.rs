//! The road surface fitted again along the vehicle's lane (`surface.refits`).
//!
//! The surface ([`super::surface::fit`]) is fitted to the first growth's road, which is the
//! near road: a road that climbs out of a sag or over a crest beyond it lies above the fit's
//! extrapolation, and the second growth stops where the climb leaves the tolerance (on
//! KITTI object testing frame 000003 the lane was other ground beyond 22 m). Fitting the
//! surface again to the whole second growth follows the climb, but also the sidewalks the
//! growth reached over low kerbs (docs/protocol.md, "the road surface refitted to the
//! second growth"). Here the refit takes, besides the first growth, only the cells of the
//! vehicle's lane strip (within `road.seed_lateral_m` of its axis: the seed strip, where no
//! sidewalk lies) that a later growth reached, and the road is grown again under the new
//! surface; this repeats while a growth reaches along the strip beyond the cells the
//! surface was fitted to, at most `surface.refits` times.

use super::grids::ToVehicle;
use super::surface::Surface;

/// The vehicle's lane strip over the fine grid's cells: each cell's position along the
/// vehicle's axis (metres) and whether it lies within the strip's half width of the axis.
#[derive(Debug, Clone)]
pub struct LaneStrip {
    along: Vec<f32>,
    inside: Vec<bool>,
}

impl LaneStrip {
    /// The strip of half width `half_m` (metres) over cells at `centres` (grid frame), for a
    /// grid whose axes lie at `grid_yaw` (radians) from the vehicle's.
    pub fn new(centres: &[[f32; 2]], grid_yaw: f32, half_m: f32) -> Self {
        let to_vehicle = ToVehicle::new(grid_yaw);
        let (along, inside) = centres
            .iter()
            .map(|&c| {
                let (x, y) = to_vehicle.of(c);
                (x, y.abs() <= half_m)
            })
            .unzip();
        Self { along, inside }
    }

    /// Whether cell `c` lies in the strip.
    pub fn contains(&self, c: usize) -> bool {
        self.inside[c]
    }

    /// The least and greatest position along the axis of the strip's cells in `set`,
    /// metres (the vehicle's own position, 0, included).
    fn reach(&self, set: &[bool]) -> (f32, f32) {
        (0..set.len())
            .filter(|&c| set[c] && self.inside[c])
            .map(|c| self.along[c])
            .fold((0.0, 0.0), |(lo, hi), x| (lo.min(x), hi.max(x)))
    }

    /// Whether `road` holds a strip cell beyond the reach of `fitted` along the axis.
    fn beyond(&self, road: &[bool], fitted: &[bool]) -> bool {
        let (lo, hi) = self.reach(fitted);
        (0..road.len()).any(|c| road[c] && self.inside[c] && !(lo..=hi).contains(&self.along[c]))
    }
}

/// After the second growth (`road`, grown from the first growth `first` under the first
/// surface): at most `refits` times, while `road` reaches along `strip` beyond the cells
/// the surface was fitted to, add its strip cells to those, `fit` the surface to them and
/// `grow` the road again under it. Returns the last surface fitted (`None`: no refit).
pub fn refit(
    strip: &LaneStrip,
    first: Vec<bool>,
    road: &mut Vec<bool>,
    refits: u32,
    mut fit: impl FnMut(&[bool]) -> Option<Surface>,
    mut grow: impl FnMut(&Surface, &mut Vec<bool>),
) -> Option<Surface> {
    let mut fitted = first;
    let mut last = None;
    for _ in 0..refits {
        if !strip.beyond(road, &fitted) {
            break;
        }
        for (f, (&r, &inside)) in fitted.iter_mut().zip(road.iter().zip(&strip.inside)) {
            *f |= r && inside;
        }
        let Some(surface) = fit(&fitted) else {
            break;
        };
        grow(&surface, road);
        last = Some(surface);
    }
    last
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Cells every metre along the axis (x) at y = 0 (in the strip) and y = 3 (out of it).
    fn cells() -> Vec<[f32; 2]> {
        (-10..=40)
            .flat_map(|x| [[x as f32, 0.0], [x as f32, 3.0]])
            .collect()
    }

    fn flat() -> Surface {
        Surface::quadratic([0.0; 6], 20.0)
    }

    #[test]
    fn the_strip_takes_cells_by_their_distance_from_the_vehicles_axis() {
        let c = cells();
        let s = LaneStrip::new(&c, 0.0, 2.0);
        assert!(s.inside[0] && !s.inside[1]);
        // A grid turned by 90 degrees: its y axis runs along the vehicle's x, backwards
        // (vehicle x = cos(yaw) gx - sin(yaw) gy, y = sin(yaw) gx + cos(yaw) gy).
        let turned = LaneStrip::new(&[[0.0, 5.0], [5.0, 0.0]], std::f32::consts::FRAC_PI_2, 2.0);
        assert!(turned.inside[0] && !turned.inside[1]);
        assert!((turned.along[0] + 5.0).abs() < 1e-5, "{:?}", turned.along);
    }

    /// Each growth reaches 5 m farther along the strip than the cells fitted: the refits go
    /// on while it does, up to the bound; cells beside the strip never enter the fit.
    #[test]
    fn refits_go_on_while_the_growth_passes_the_fitted_strip() {
        let c = cells();
        let strip = LaneStrip::new(&c, 0.0, 2.0);
        let upto = |x: f32| -> Vec<bool> { c.iter().map(|p| p[0] >= -5.0 && p[0] <= x).collect() };
        let first = upto(5.0);
        let mut road = upto(10.0);
        let mut fitted_sets: Vec<Vec<bool>> = Vec::new();
        let mut reach = 10.0;
        let last = refit(
            &strip,
            first.clone(),
            &mut road,
            3,
            |set| {
                fitted_sets.push(set.to_vec());
                Some(flat())
            },
            |_, r| {
                reach += 5.0;
                *r = upto(reach);
            },
        );
        assert!(last.is_some());
        assert_eq!(fitted_sets.len(), 3, "bounded by refits");
        for (k, set) in fitted_sets.iter().enumerate() {
            let far = c
                .iter()
                .zip(set)
                .filter(|(_, &s)| s)
                .map(|(p, _)| p[0])
                .fold(0.0, f32::max);
            assert_eq!(far, 10.0 + 5.0 * k as f32, "refit {k}");
            // Out of the strip only the first growth's cells.
            for (i, p) in c.iter().enumerate() {
                if p[1] > 2.0 {
                    assert_eq!(set[i], first[i], "cell {p:?} in refit {k}");
                }
            }
        }
        // A growth that stays within the fitted strip stops the refits at once.
        let mut road = upto(5.0);
        let mut n = 0;
        let last = refit(
            &strip,
            upto(5.0),
            &mut road,
            3,
            |_| {
                n += 1;
                Some(flat())
            },
            |_, _| {},
        );
        assert!(last.is_none() && n == 0);
    }
}
