//! A whole scene: ground, objects and the ego trajectory, with one ray cast for both sensors.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

use crate::error::SimError;
use crate::ground::{Ground, GroundMaterial};
use std::borrow::Cow;

use crate::moving::{self, Mover};
use crate::objects::{self, Objects};
use crate::params::SceneParams;
use crate::route::Route;

/// What a ray hit.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Surface {
    /// The ground, with its material.
    Ground(GroundMaterial),
    /// The object with this index in [`Scene::objects`].
    Object(usize),
}

/// A ray hit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hit {
    /// Distance along the (unit) ray direction, metres.
    pub t: f64,
    /// Hit point, world frame, metres.
    pub point: [f64; 3],
    /// Unit surface normal (for the ground only when asked for, else straight up).
    pub normal: [f64; 3],
    /// SemanticKITTI class.
    pub class: u16,
    /// Instance id (0 for the ground).
    pub instance: u16,
    /// The surface hit.
    pub surface: Surface,
}

/// A generated scene (deterministic in its parameters).
#[derive(Debug, Clone)]
pub struct Scene {
    /// The resolved parameters it was built from.
    pub params: SceneParams,
    /// The ground.
    pub ground: Ground,
    /// The objects that stand still.
    pub objects: Objects,
    /// The vehicles that move between frames (placed per frame by [`Scene::at_frame`]).
    pub movers: Vec<Mover>,
}

impl Scene {
    /// Build the scene of `params` (resolved and validated first).
    pub fn generate(params: &SceneParams) -> Result<Scene, SimError> {
        let params = params.resolved()?;
        let route = Route::generate(&params.road, params.route_length(), params.seed);
        let ground = Ground::generate(&params.road, route, params.seed);
        let items = objects::place(&ground, &params.objects, params.seed);
        let movers = moving::place(
            &ground,
            &params.objects,
            params.road.lanes,
            params.ego.lane,
            params.seed,
        );
        Ok(Scene {
            params,
            ground,
            objects: Objects::new(items),
            movers,
        })
    }

    /// The scene as both sensors see it at frame `i`: itself when nothing moves, else a copy
    /// whose objects include the movers where they have driven to by the frame's time.
    pub fn at_frame(&self, i: usize) -> Cow<'_, Scene> {
        if self.movers.is_empty() {
            return Cow::Borrowed(self);
        }
        let t = i as f64 / self.params.ego.frame_rate;
        let mut items = self.objects.items.clone();
        items.extend(moving::parts_at(
            &self.ground,
            &self.movers,
            self.params.seed,
            t,
        ));
        Cow::Owned(Scene {
            params: self.params.clone(),
            ground: self.ground.clone(),
            objects: Objects::new(items),
            movers: Vec::new(),
        })
    }

    /// First hit of the ray `o + t d` (`d` unit) for `t` in `(t_min, t_max)`.
    /// `ground_normal` asks for the ground's normal (four extra height evaluations).
    pub fn cast(
        &self,
        o: [f64; 3],
        d: [f64; 3],
        t_min: f64,
        t_max: f64,
        ground_normal: bool,
    ) -> Option<Hit> {
        let oh = self.objects.cast(o, d, t_max).filter(|h| h.t > t_min);
        let t_ground_max = oh.map(|h| h.t).unwrap_or(t_max);
        if let Some((t, gs)) = self.ground.cast(o, d, t_min, t_ground_max) {
            let point = [o[0] + t * d[0], o[1] + t * d[1], o[2] + t * d[2]];
            let normal = if ground_normal {
                self.ground.normal(point[0], point[1], 0.03)
            } else {
                [0.0, 0.0, 1.0]
            };
            return Some(Hit {
                t,
                point,
                normal,
                class: gs.class,
                instance: 0,
                surface: Surface::Ground(gs.material),
            });
        }
        let h = oh?;
        let ob = &self.objects.items[h.index];
        let point = [o[0] + h.t * d[0], o[1] + h.t * d[1], o[2] + h.t * d[2]];
        Some(Hit {
            t: h.t,
            point,
            normal: h.normal,
            class: ob.class,
            instance: ob.instance,
            surface: Surface::Object(h.index),
        })
    }

    /// Pose of the vehicle (road contact point under the lidar, x forward, y left, z up) in the
    /// world at frame `i`: driving the centre of lane `ego.lane` (0 = the outer right lane), pitched with the grade and rolled
    /// with the camber.
    pub fn vehicle_pose(&self, i: usize) -> Isometry3<f64> {
        let e = &self.params.ego;
        let s = e.start + i as f64 * e.speed / e.frame_rate;
        let (c, d, _) = self.ground.route.at(s);
        let off = self.ground.lane_centre(e.lane);
        let p = [c[0] + d[1] * off, c[1] - d[0] * off];
        let z = self.ground.height(p[0], p[1]);
        let yaw = d[1].atan2(d[0]);
        let pitch = self.ground.route.grade(s).atan();
        let roll = self.params.road.camber.atan();
        let r = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw)
            * UnitQuaternion::from_axis_angle(&Vector3::y_axis(), -pitch)
            * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), roll);
        Isometry3::from_parts(Translation3::new(p[0], p[1], z), r)
    }

    /// Pose of the lidar in the world at frame `i` (`world_from_lidar`): the vehicle pose, then
    /// the mount height, the pitch `tilt_deg` and the roll `roll_deg`.
    pub fn lidar_pose(&self, i: usize) -> Isometry3<f64> {
        let l = &self.params.lidar;
        let mut tilt = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), l.tilt_deg.to_radians());
        if l.roll_deg != 0.0 {
            tilt *= UnitQuaternion::from_axis_angle(&Vector3::x_axis(), l.roll_deg.to_radians());
        }
        let mount = Isometry3::from_parts(Translation3::new(0.0, 0.0, l.mount_height), tilt);
        self.vehicle_pose(i) * mount
    }
}
