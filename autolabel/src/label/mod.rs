//! The classical road labeller: per point of a lidar scan, road (40), ground that is not road
//! (49), not ground (99) or unknown (0), in SemanticKITTI ids.
//!
//! [`Labeller::label`] runs six typed stages, one file each, each a small struct handed to
//! the next (the structs keep their buffers between scans, per thread):
//! 1. [`preprocess::Levelled`]: range limits, ego box, non-finite points (label 0), levelling
//!    by the [`mount`] (given, or estimated from the scan), each point's fine cell and coarse
//!    bin ([`zones`], [`grids`]).
//! 2. [`candidates::Candidates`]: per coarse bin a robust plane ([`plane`]: lowest-point
//!    seeds, RANSAC, PCA) gated on uprightness, elevation and flatness ([`gates`]); points
//!    near the bin's plane (or the nearest inner accepted plane) are ground candidates.
//!    With intensity, the channel is levelled beam by beam ([`beams`]).
//! 3. [`ground::GroundCells`]: per fine cell the ground height, spread and intensity of the
//!    candidates ([`roughness`]); ground = cells connected to the vehicle's ground by bounded
//!    steps ([`region_grow`]); the lowest points of walls that sparse rings meet above their
//!    foot are not ground ([`walls`]).
//! 4. [`road::RoadCells`]: road = smooth ground connected to the vehicle's own lane, bounded
//!    by curbs, rough ground and (with intensity) other surfaces ([`curbs`]); a road surface
//!    fitted from below ([`surface`]) bounds a second growth.
//! 5. [`points::assign`]: the per-point labels.
//! 6. [`gutter::Gutters`]: road points beyond a gutter (the cross slope's concave kink where
//!    no curb stands) become other ground.
//!
//! [`Segmenter`] is the interface every labelling method implements ([`Labeller`] is the
//! default one), so a second method can be scored by the same tools.

pub mod beams;
pub mod brightness;
pub mod candidates;
pub mod checks;
pub mod curbs;
pub mod eval;
pub mod gates;
pub mod grids;
pub mod ground;
pub mod ground_slope;
pub mod gutter;
pub mod lane_refit;
pub mod mount;
pub mod params;
pub mod plane;
pub mod points;
pub mod preprocess;
pub mod presets;
pub mod region_grow;
pub mod result;
pub mod road;
pub mod roughness;
pub mod seeds;
pub mod segmenter;
pub mod smoothness;
pub mod surface;
pub mod track;
pub mod tune;
pub mod walls;
pub mod zones;

pub use candidates::BinPlane;
pub use checks::Warning;
pub use eval::{Confusion, Scores};
pub use mount::Mount;
pub use params::{LabelError, LabelParams};
pub use plane::Plane;
pub use result::{Inspection, LabelResult, LabelStats};
pub use segmenter::Segmenter;

use crate::PointCloud;
use candidates::Candidates;
use grids::Grids;
use ground::GroundCells;
use preprocess::Levelled;
use road::RoadCells;
use std::time::Instant;
use zones::FineGrid;

/// The labeller: validated params plus the grids derived from them. It is `Sync`: label
/// frames in parallel with one labeller.
#[derive(Debug, Clone)]
pub struct Labeller {
    params: LabelParams,
    grids: Grids,
}

/// The stages' outputs, kept per thread between scans (no page faults on fresh allocations
/// per scan).
#[derive(Default)]
struct Stages {
    lev: Levelled,
    cand: Candidates,
    ground: GroundCells,
    road: RoadCells,
    walls: Vec<bool>,
    wall_scratch: walls::Scratch,
    gutters: gutter::Gutters,
    beams: beams::Levelling,
    /// Each point's elevation tangent in the sensor frame (a single scan's).
    elevation: Vec<f32>,
}

thread_local! {
    static STAGES: std::cell::RefCell<Stages> = std::cell::RefCell::new(Stages::default());
}

fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

impl Labeller {
    /// Validate the params and build the grids.
    pub fn new(params: LabelParams) -> Result<Self, LabelError> {
        params.validate()?;
        let grids = Grids::new(&params);
        Ok(Self { params, grids })
    }

    /// The validated params.
    pub fn params(&self) -> &LabelParams {
        &self.params
    }

    /// The fine grid in use.
    pub fn grid(&self) -> &FineGrid {
        &self.grids.fine
    }

    /// Label one scan.
    pub fn label(&self, cloud: &PointCloud) -> Result<LabelResult, LabelError> {
        self.run(cloud, false, &[], None).map(|(r, _)| r)
    }

    /// Label a cloud gathered from several scans, `sources` holding where each scan's
    /// points start (ascending, the first 0; see [`crate::accumulate`]). A cell's roughness
    /// is then its ground's spread within each scan, pooled: the rings of different scans
    /// in one cell lie at different ranges (on a grade or camber, a few centimetres apart),
    /// which is no roughness of the surface. `elevation`, where given, is each point's
    /// elevation tangent in its own scan's sensor frame (the scans of one sensor share their
    /// beams): the intensity is then levelled beam by beam over the whole cloud, and a cell
    /// whose points of one scan lie on one ring is told (its scatter taken along the ring);
    /// without it a gathered cloud is not levelled and no cell counts as one ring. With fewer
    /// than two sources and no `elevation`, as [`Self::label`].
    pub fn label_sources(
        &self,
        cloud: &PointCloud,
        sources: &[usize],
        elevation: Option<&[f32]>,
    ) -> Result<LabelResult, LabelError> {
        self.run(cloud, false, sources, elevation).map(|(r, _)| r)
    }

    /// Label one scan and return the fine grid's intermediate state too (for inspection
    /// and tests).
    pub fn inspect(&self, cloud: &PointCloud) -> Result<(LabelResult, Inspection), LabelError> {
        self.run(cloud, true, &[], None)
            .map(|(r, i)| (r, i.unwrap_or_else(Inspection::empty)))
    }

    /// The mount to level this scan with, the estimate (when one was made) and the
    /// mount's warning: the given mount, checked against the estimate (`mount.check`), or
    /// the estimate (`mount.estimate`).
    fn mount(&self, cloud: &PointCloud) -> (Mount, Option<Mount>, Option<Warning>) {
        let m = &self.params.mount;
        let given = Mount::given(m);
        if !(m.estimate || m.check) {
            return (given, None, None);
        }
        let Some(est) = mount::estimate(cloud, &self.params.preprocess, m) else {
            return (given, None, Some(Warning::MountNotEstimated));
        };
        if m.estimate {
            return (est, Some(est), None);
        }
        let tilt = checks::tilt_between(&given, &est);
        if (est.height_m - given.height_m).abs() > m.max_height_diff_m || tilt > m.max_tilt_diff_deg
        {
            let w = Warning::MountDisagrees {
                given_height_m: given.height_m,
                estimated_height_m: est.height_m,
                tilt_diff_deg: tilt,
            };
            (est, Some(est), Some(w))
        } else {
            (given, Some(est), None)
        }
    }

    /// The intensity channel the cues use for this scan (`None`: off), and the warning when
    /// the channel carries no information.
    fn intensity<'a>(&self, cloud: &'a PointCloud) -> (Option<&'a [f32]>, Option<Warning>) {
        let p = &self.params;
        let Some(it) = cloud
            .intensity
            .as_deref()
            .filter(|_| p.roughness.use_intensity)
        else {
            return (None, None);
        };
        let distinct = checks::intensity_values(it);
        if distinct < p.checks.min_intensity_values {
            (None, Some(Warning::IntensityUninformative { distinct }))
        } else {
            (Some(it), None)
        }
    }

    fn run(
        &self,
        cloud: &PointCloud,
        inspect: bool,
        sources: &[usize],
        elevation: Option<&[f32]>,
    ) -> Result<(LabelResult, Option<Inspection>), LabelError> {
        check_input(cloud, elevation)?;
        let (p, g) = (&self.params, &self.grids);
        let mut s = STAGES.with(|s| std::mem::take(&mut *s.borrow_mut()));
        let t0 = Instant::now();
        let (mount, mount_estimate, mount_warning) = self.mount(cloud);
        let mut warnings: Vec<Warning> = mount_warning.into_iter().collect();
        s.lev.compute(cloud, &p.preprocess, &mount, g);
        let ms_preprocess = ms(t0);
        let t1 = Instant::now();
        s.cand.compute(&s.lev, g, p);
        let ms_planes = ms(t1);
        let t2 = Instant::now();
        let (inten, intensity_warning) = self.intensity(cloud);
        warnings.extend(intensity_warning);
        let elevation = sensor_elevation(cloud, elevation, sources, &mut s.elevation);
        // Levelled beam by beam (in an accumulated window only by each point's elevation in
        // its own scan's frame: the window's coordinates name no beam).
        let inten = match (inten, elevation) {
            (Some(it), Some(e)) if p.beams.level_intensity => {
                s.beams.compute(it, &s.lev, &s.cand, &p.beams, e);
                Some(&s.beams.intensity[..])
            }
            (other, _) => other,
        };
        s.ground
            .compute(&s.lev, &s.cand, inten, elevation, sources, g, p);
        let st = &s.ground;
        let (wf, ws) = (&mut s.walls, &mut s.wall_scratch);
        walls::wall_feet(&s.lev, &s.cand, &st.stats, &st.ground, &g.fine, p, ws, wf);
        let ms_ground = ms(t2);
        let t3 = Instant::now();
        s.road.compute(&s.lev, &s.cand, &s.ground, inten, g, p);
        let mut labels = points::assign(&s.lev, &s.cand, &s.ground, &s.road, &s.walls, g, p);
        let gutter_points = if inten.is_none() || p.gutter.with_intensity {
            let surface = s.road.surface.as_ref();
            let rings = elevation.filter(|_| sources.len() <= 1 && p.gutter.ring_min_points > 0);
            s.gutters
                .compute(&s.lev, surface, rings, &mut labels, &p.gutter)
        } else {
            0
        };
        let counts = points::Counts::of(&labels);
        let count = |v: &[bool]| v.iter().filter(|&&b| b).count();
        let stats = LabelStats {
            points: cloud.len(),
            road: counts.road,
            other_ground: counts.other_ground,
            not_ground: counts.not_ground,
            unknown: counts.unknown,
            bins_fitted: s.cand.planes.len(),
            bins_ground: s.cand.bins_ground,
            ground_cells: count(&s.ground.ground),
            road_cells: count(&s.road.road),
            curb_cells: count(&s.road.curb),
            wall_points: count(&s.walls),
            gutter_points,
            used_intensity: inten.is_some(),
            seed_scatter_m: s.road.refs.smoothness.map(|m| m.median_m),
            ms_preprocess,
            ms_planes,
            ms_ground,
            ms_road: ms(t3),
            ms_total: ms(t0),
        };
        let considered = s.lev.n_valid;
        warnings.extend(checks::result_warnings(
            counts.road + counts.other_ground,
            counts.road,
            considered,
            &p.checks,
        ));
        let insp = inspect.then(|| Inspection {
            cell: s.lev.cell.clone(),
            z: s.lev.z.clone(),
            cells: s.ground.stats.clone(),
            ground: s.ground.ground.clone(),
            seeds: s.road.seeds.clone(),
            road: s.road.road.clone(),
            curb: s.road.curb.clone(),
            surface: s.road.surface.clone(),
        });
        let planes = std::mem::take(&mut s.cand.planes);
        STAGES.with(|c| *c.borrow_mut() = s);
        Ok((
            LabelResult {
                labels,
                mount,
                mount_estimate,
                planes,
                stats,
                warnings,
            },
            insp,
        ))
    }
}

/// A cloud whose fields differ in length, or elevations given for another number of points,
/// is refused.
/// Each point's elevation tangent in its own scan's sensor frame (its beam): `given` for a
/// window, the scan's own for one scan (computed into `buf`); none in a window gathered
/// without it (the window's coordinates name no beam).
fn sensor_elevation<'a>(
    cloud: &PointCloud,
    given: Option<&'a [f32]>,
    sources: &[usize],
    buf: &'a mut Vec<f32>,
) -> Option<&'a [f32]> {
    match given {
        Some(e) => Some(e),
        None if sources.len() <= 1 => {
            buf.clear();
            buf.extend(beams::elevation_tangents(cloud));
            Some(&buf[..])
        }
        None => None,
    }
}

fn check_input(cloud: &PointCloud, elevation: Option<&[f32]>) -> Result<(), LabelError> {
    if !cloud.is_consistent() {
        return Err(LabelError::BadCloud(format!(
            "fields of different lengths (x has {} values, y {}, z {})",
            cloud.x.len(),
            cloud.y.len(),
            cloud.z.len()
        )));
    }
    if let Some(e) = elevation.filter(|e| e.len() != cloud.len()) {
        return Err(LabelError::BadCloud(format!(
            "{} elevations for {} points",
            e.len(),
            cloud.len()
        )));
    }
    Ok(())
}

/// Label one scan with these params (validates them; for many scans build a [`Labeller`]).
pub fn label_cloud(cloud: &PointCloud, params: &LabelParams) -> Result<LabelResult, LabelError> {
    Labeller::new(params.clone())?.label(cloud)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A window's elevations for another number of points than its cloud's are refused,
    /// not dropped (the window would go unlevelled without a word); as many are taken.
    #[test]
    fn elevations_for_another_cloud_are_refused() {
        let cloud = PointCloud::from_xyz(vec![10.0, 12.0], vec![0.0, 1.0], vec![-1.7, -1.7]);
        let lab = Labeller::new(presets::hdl_64e()).unwrap();
        let err = lab
            .label_sources(&cloud, &[0, 1], Some(&[-0.17]))
            .unwrap_err();
        assert!(
            err.to_string().contains("1 elevations for 2 points"),
            "{err}"
        );
        assert!(lab
            .label_sources(&cloud, &[0, 1], Some(&[-0.17, -0.14]))
            .is_ok());
    }
}
