//! Objects beside and on the road (cars, pedestrians, poles, fences, buildings, trees) as
//! `parry3d` shapes in a bounding-volume hierarchy, placed on the ground of a scene.

use autolabel::classes;
use parry3d::bounding_volume::Aabb;
use parry3d::math::{Pose, Rot3, Vec3};
use parry3d::partitioning::{Bvh, BvhBuildStrategy};
use parry3d::query::{Ray, RayCast};
use parry3d::shape::{Ball, Capsule, Cuboid};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use crate::ground::Ground;
use crate::params::ObjectParams;

/// Surface materials of objects.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ObjectMaterial {
    /// Painted car body.
    CarPaint,
    /// Car windows.
    Glass,
    /// Clothes and skin.
    Person,
    /// Metal poles.
    Metal,
    /// Wooden fence boards.
    Wood,
    /// Building facade with windows.
    Facade,
    /// Tree bark.
    Bark,
    /// Leaves of a canopy.
    Foliage,
}

/// A shape with an analytic ray cast.
#[derive(Debug, Clone, Copy)]
pub enum ObjectShape {
    /// A box.
    Cuboid(Cuboid),
    /// A sphere.
    Ball(Ball),
    /// A capsule along the world z axis.
    Capsule(Capsule),
}

/// One solid of the scene.
#[derive(Debug, Clone, Copy)]
pub struct Object {
    /// Shape in its local frame.
    pub shape: ObjectShape,
    /// Pose of the local frame in the world.
    pub pose: Pose,
    /// SemanticKITTI class.
    pub class: u16,
    /// Instance id (shared by the parts of one car or tree).
    pub instance: u16,
    /// Material.
    pub material: ObjectMaterial,
    /// Base colour, linear RGB in 0..1.
    pub colour: [f32; 3],
}

impl Object {
    fn aabb(&self) -> Aabb {
        match &self.shape {
            ObjectShape::Cuboid(s) => s.aabb(&self.pose),
            ObjectShape::Ball(s) => s.aabb(&self.pose),
            ObjectShape::Capsule(s) => s.aabb(&self.pose),
        }
    }

    fn cast(&self, ray: &Ray, max_t: f32) -> Option<f32> {
        match &self.shape {
            ObjectShape::Cuboid(s) => s.cast_ray(&self.pose, ray, max_t, true),
            ObjectShape::Ball(s) => s.cast_ray(&self.pose, ray, max_t, true),
            ObjectShape::Capsule(s) => s.cast_ray(&self.pose, ray, max_t, true),
        }
    }

    fn normal(&self, ray: &Ray, max_t: f32) -> Option<Vec3> {
        let hit = match &self.shape {
            ObjectShape::Cuboid(s) => s.cast_ray_and_get_normal(&self.pose, ray, max_t, true),
            ObjectShape::Ball(s) => s.cast_ray_and_get_normal(&self.pose, ray, max_t, true),
            ObjectShape::Capsule(s) => s.cast_ray_and_get_normal(&self.pose, ray, max_t, true),
        };
        hit.map(|h| h.normal)
    }
}

/// All objects of a scene and their BVH.
#[derive(Debug, Clone)]
pub struct Objects {
    /// The objects, indexed by the BVH leaves.
    pub items: Vec<Object>,
    bvh: Bvh,
}

/// A ray hit on an object.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObjectHit {
    /// Index into [`Objects::items`].
    pub index: usize,
    /// Distance along the ray, metres.
    pub t: f64,
    /// Outward unit normal.
    pub normal: [f64; 3],
}

fn v3(a: [f64; 3]) -> Vec3 {
    Vec3::new(a[0] as f32, a[1] as f32, a[2] as f32)
}

impl Objects {
    /// Build the BVH over a list of objects.
    pub fn new(items: Vec<Object>) -> Objects {
        let aabbs: Vec<Aabb> = items.iter().map(Object::aabb).collect();
        let bvh = Bvh::from_leaves(BvhBuildStrategy::default(), &aabbs);
        Objects { items, bvh }
    }

    /// Nearest object hit along `o + t d` (`d` unit) with `t < t_max`.
    pub fn cast(&self, o: [f64; 3], d: [f64; 3], t_max: f64) -> Option<ObjectHit> {
        if self.items.is_empty() {
            return None;
        }
        let ray = Ray::new(v3(o), v3(d));
        let (i, t) = self.bvh.cast_ray(&ray, t_max as f32, |i, best| {
            self.items[i as usize].cast(&ray, best)
        })?;
        let n = self.items[i as usize]
            .normal(&ray, t * 1.001 + 1e-4)
            .unwrap_or(-ray.dir);
        Some(ObjectHit {
            index: i as usize,
            t: t as f64,
            normal: [n.x as f64, n.y as f64, n.z as f64],
        })
    }

    /// True when any object lies along `o + t d` for `t < t_max` (shadow rays).
    pub fn blocked(&self, o: [f64; 3], d: [f64; 3], t_max: f64) -> bool {
        if self.items.is_empty() {
            return false;
        }
        let ray = Ray::new(v3(o), v3(d));
        self.bvh
            .cast_ray(&ray, t_max as f32, |i, best| {
                self.items[i as usize].cast(&ray, best)
            })
            .is_some()
    }
}

const CAR_COLOURS: [[f32; 3]; 7] = [
    [0.85, 0.85, 0.85],
    [0.55, 0.56, 0.58],
    [0.05, 0.05, 0.06],
    [0.55, 0.06, 0.05],
    [0.08, 0.15, 0.45],
    [0.25, 0.26, 0.27],
    [0.6, 0.55, 0.4],
];
const FACADE_COLOURS: [[f32; 3]; 5] = [
    [0.75, 0.68, 0.55],
    [0.6, 0.6, 0.62],
    [0.55, 0.27, 0.2],
    [0.85, 0.83, 0.8],
    [0.8, 0.7, 0.4],
];

/// Distance between guard rail posts, metres.
pub const RAIL_POST_SPACING: f64 = 2.0;

struct Placer<'a> {
    g: &'a Ground,
    items: Vec<Object>,
    /// Sort key of the object being placed: (distance along the road, kind * 2 + side).
    key: (f64, u32),
    /// Sort key of every instance handed out (index = temporary instance - 1).
    group_keys: Vec<(f64, u32)>,
}

impl Placer<'_> {
    /// World point at road coordinates `(s, n)`, with the road direction there.
    fn at(&self, s: f64, n: f64) -> ([f64; 2], [f64; 2]) {
        let (c, d, _) = self.g.route.at(s);
        ([c[0] - d[1] * n, c[1] + d[0] * n], d)
    }

    fn class_at(&self, p: [f64; 2]) -> u16 {
        self.g.sample(p[0], p[1]).class
    }

    /// A temporary instance id; [`Placer::finish`] renumbers them in road order.
    fn instance(&mut self) -> u16 {
        self.group_keys.push(self.key);
        self.group_keys.len() as u16
    }

    /// Renumber instances by position along the road (then kind and side), so an object keeps
    /// its id when the route is made longer.
    fn finish(mut self) -> Vec<Object> {
        let mut order: Vec<usize> = (0..self.group_keys.len()).collect();
        order.sort_by(|&a, &b| {
            let (ka, kb) = (self.group_keys[a], self.group_keys[b]);
            ka.0.total_cmp(&kb.0).then(ka.1.cmp(&kb.1)).then(a.cmp(&b))
        });
        let mut new_id = vec![0u16; self.group_keys.len()];
        for (rank, &g) in order.iter().enumerate() {
            new_id[g] = (rank % 65535) as u16 + 1;
        }
        for it in &mut self.items {
            it.instance = new_id[it.instance as usize - 1];
        }
        self.items
    }

    fn push(
        &mut self,
        shape: ObjectShape,
        pose: Pose,
        class: u16,
        inst: u16,
        material: ObjectMaterial,
        colour: [f32; 3],
    ) {
        self.items.push(Object {
            shape,
            pose,
            class,
            instance: inst,
            material,
            colour,
        });
    }

    fn car(&mut self, p: [f64; 2], yaw: f64, rng: &mut ChaCha8Rng) {
        let len = rng.gen_range(3.9..4.8);
        let wid = rng.gen_range(1.7..1.9);
        let z0 = self.g.height(p[0], p[1]);
        let colour = CAR_COLOURS[rng.gen_range(0..CAR_COLOURS.len())];
        let inst = self.instance();
        let rot = Rot3::from_rotation_z(yaw as f32);
        let body_h = rng.gen_range(0.7..0.85);
        let body = Cuboid::new(Vec3::new(
            len as f32 / 2.0,
            wid as f32 / 2.0,
            body_h as f32 / 2.0,
        ));
        let bz = z0 + 0.3 + body_h / 2.0;
        let pose = Pose::from_parts(v3([p[0], p[1], bz]), rot);
        self.push(
            ObjectShape::Cuboid(body),
            pose,
            classes::CAR,
            inst,
            ObjectMaterial::CarPaint,
            colour,
        );
        // Wheels region below the body: a narrower box down to the ground.
        let under = Cuboid::new(Vec3::new(
            len as f32 / 2.0 - 0.4,
            wid as f32 / 2.0 - 0.1,
            0.2,
        ));
        let pose = Pose::from_parts(v3([p[0], p[1], z0 + 0.18]), rot);
        self.push(
            ObjectShape::Cuboid(under),
            pose,
            classes::CAR,
            inst,
            ObjectMaterial::Glass,
            [0.03, 0.03, 0.03],
        );
        let cab_l = len * rng.gen_range(0.45..0.6);
        let cab_h = rng.gen_range(0.45..0.6);
        let cab = Cuboid::new(Vec3::new(
            cab_l as f32 / 2.0,
            wid as f32 / 2.0 - 0.08,
            cab_h as f32 / 2.0,
        ));
        let back = -0.1 * len;
        let c = [
            p[0] + back * yaw.cos(),
            p[1] + back * yaw.sin(),
            z0 + 0.3 + body_h + cab_h / 2.0,
        ];
        self.push(
            ObjectShape::Cuboid(cab),
            Pose::from_parts(v3(c), rot),
            classes::CAR,
            inst,
            ObjectMaterial::Glass,
            [0.08, 0.09, 0.1],
        );
    }

    fn person(&mut self, p: [f64; 2], rng: &mut ChaCha8Rng) {
        let h = rng.gen_range(1.55..1.9);
        let r = rng.gen_range(0.2..0.27);
        let z0 = self.g.height(p[0], p[1]);
        let inst = self.instance();
        let colour = [
            rng.gen_range(0.05..0.7),
            rng.gen_range(0.05..0.6),
            rng.gen_range(0.05..0.6),
        ];
        let cap = Capsule::new_z((h / 2.0 - r) as f32, r as f32);
        let pose = Pose::from_translation(v3([p[0], p[1], z0 + h / 2.0]));
        self.push(
            ObjectShape::Capsule(cap),
            pose,
            classes::PERSON,
            inst,
            ObjectMaterial::Person,
            colour,
        );
    }

    fn pole(&mut self, p: [f64; 2], rng: &mut ChaCha8Rng) {
        let h = rng.gen_range(5.0..8.0);
        let r = rng.gen_range(0.06..0.1);
        let z0 = self.g.height(p[0], p[1]);
        let inst = self.instance();
        let cap = Capsule::new_z((h / 2.0) as f32, r as f32);
        let pose = Pose::from_translation(v3([p[0], p[1], z0 + h / 2.0 - 0.1]));
        self.push(
            ObjectShape::Capsule(cap),
            pose,
            classes::POLE,
            inst,
            ObjectMaterial::Metal,
            [0.45, 0.46, 0.48],
        );
    }

    /// A guard rail along side `side` (0 right, 1 left) of the whole road, `offset` metres
    /// beyond the carriageway edge: posts every [`RAIL_POST_SPACING`] metres and a rail
    /// 0.45-0.75 m above the ground between them, one instance per 40 m, skipped across
    /// crossing roads.
    fn guard_rail(&mut self, side: usize, offset: f64) {
        let g = self.g;
        let sg = if side == 1 { 1.0 } else { -1.0 };
        let n = sg * (g.half_width + offset);
        let len = g.route.length();
        let (mut inst, mut inst_block) = (0, None);
        let mut s = 1.0;
        while s + RAIL_POST_SPACING < len {
            let (q, d) = self.at(s, n);
            let (q1, _) = self.at(s + RAIL_POST_SPACING, n);
            let crossing =
                g.crossing_at(q[0], q[1]).is_some() || g.crossing_at(q1[0], q1[1]).is_some();
            if crossing {
                s += RAIL_POST_SPACING;
                continue;
            }
            let block = (s / crate::ground::BLOCK) as u32;
            if inst_block != Some(block) {
                self.key = (block as f64 * crate::ground::BLOCK, 10 + side as u32);
                inst = self.instance();
                inst_block = Some(block);
            }
            let yaw = d[1].atan2(d[0]) as f32;
            let z0 = g.height(q[0], q[1]);
            let post = Cuboid::new(Vec3::new(0.05, 0.05, 0.375));
            self.push(
                ObjectShape::Cuboid(post),
                Pose::from_parts(v3([q[0], q[1], z0 + 0.375]), Rot3::from_rotation_z(yaw)),
                classes::FENCE,
                inst,
                ObjectMaterial::Metal,
                [0.55, 0.56, 0.58],
            );
            // The rail from this post to the next, straight between them.
            let mid = [0.5 * (q[0] + q1[0]), 0.5 * (q[1] + q1[1])];
            let (dx, dy) = (q1[0] - q[0], q1[1] - q[1]);
            let half = 0.5 * (dx * dx + dy * dy).sqrt() + 0.02;
            let z1 = g.height(q1[0], q1[1]);
            let rail = Cuboid::new(Vec3::new(half as f32, 0.03, 0.15));
            self.push(
                ObjectShape::Cuboid(rail),
                Pose::from_parts(
                    v3([mid[0], mid[1], 0.5 * (z0 + z1) + 0.6]),
                    Rot3::from_rotation_z(dy.atan2(dx) as f32),
                ),
                classes::FENCE,
                inst,
                ObjectMaterial::Metal,
                [0.6, 0.61, 0.63],
            );
            s += RAIL_POST_SPACING;
        }
    }

    fn tree(&mut self, p: [f64; 2], towards_road: [f64; 2], rng: &mut ChaCha8Rng) {
        let trunk_h = rng.gen_range(2.5..4.0);
        let tr = rng.gen_range(0.12..0.25);
        let cr = rng.gen_range(2.2..3.8);
        let z0 = self.g.height(p[0], p[1]);
        let inst = self.instance();
        let cap = Capsule::new_z((trunk_h / 2.0) as f32, tr as f32);
        let pose = Pose::from_translation(v3([p[0], p[1], z0 + trunk_h / 2.0]));
        self.push(
            ObjectShape::Capsule(cap),
            pose,
            classes::TRUNK,
            inst,
            ObjectMaterial::Bark,
            [0.3, 0.2, 0.12],
        );
        let shift = rng.gen_range(0.5..1.5);
        let c = [
            p[0] + towards_road[0] * shift,
            p[1] + towards_road[1] * shift,
            z0 + trunk_h + 0.7 * cr,
        ];
        let g = rng.gen_range(0.8..1.2);
        let colour = [0.08 * g, 0.22 * g, 0.06 * g];
        self.push(
            ObjectShape::Ball(Ball::new(cr as f32)),
            Pose::from_translation(v3(c)),
            classes::VEGETATION,
            inst,
            ObjectMaterial::Foliage,
            colour,
        );
    }
}

/// The parts of one car (body, underbody, cabin) standing at `p` with heading `yaw`, its
/// shape drawn from `rng`, all of class `class` and instance `instance`.
pub(crate) fn car_parts(
    g: &Ground,
    p: [f64; 2],
    yaw: f64,
    class: u16,
    instance: u16,
    rng: &mut ChaCha8Rng,
) -> Vec<Object> {
    let mut pl = Placer {
        g,
        items: Vec::new(),
        key: (0.0, 0),
        group_keys: Vec::new(),
    };
    pl.car(p, yaw, rng);
    for it in &mut pl.items {
        it.class = class;
        it.instance = instance;
    }
    pl.items
}

/// Place every object along the ground's main road.
///
/// Each kind of object on each side draws from its own random stream of `seed`, and instance
/// ids follow the road, so a longer route starts with the same objects and ids.
pub fn place(g: &Ground, p: &ObjectParams, seed: u64) -> Vec<Object> {
    let mut pl = Placer {
        g,
        items: Vec::new(),
        key: (0.0, 0),
        group_keys: Vec::new(),
    };
    let len = g.route.length();
    let w = g.half_width;
    let poisson_step = |rng: &mut ChaCha8Rng, per_100m: f64| {
        -(1.0 - rng.gen::<f64>()).ln() * 100.0 / per_100m.max(1e-9)
    };
    for side in 0..2 {
        let sg = if side == 1 { 1.0 } else { -1.0 };
        let code = |kind: u32| kind * 2 + side as u32;
        let stream = |kind: u32| crate::route::stream(seed, 100 + code(kind) as u64);
        // Parked cars every 6 m along the bays.
        let rng = &mut stream(0);
        let mut s = 4.0;
        while s < len - 4.0 {
            let (_, _, parking) = g.side_at(s, side);
            if parking && rng.gen::<f64>() < p.parked_car_fill {
                let (q, d) = pl.at(s, sg * (w + 0.5 * 2.3));
                if pl.class_at(q) == classes::PARKING {
                    let yaw = d[1].atan2(d[0]) + rng.gen_range(-0.05..0.05);
                    pl.key = (s, code(0));
                    pl.car(q, yaw, rng);
                }
            }
            s += 6.0;
        }
        // Pedestrians on the sidewalk.
        let rng = &mut stream(1);
        let mut s = poisson_step(rng, p.pedestrians);
        while s < len {
            let c0 = g.curb_offset(s, side);
            let (_, sw, _) = g.side_at(s, side);
            let (q, _) = pl.at(s, sg * (c0 + rng.gen_range(0.4..(sw - 0.3).max(0.5))));
            if pl.class_at(q) == classes::SIDEWALK {
                pl.key = (s, code(1));
                pl.person(q, rng);
            }
            s += poisson_step(rng, p.pedestrians);
        }
        // Poles near the curb.
        let rng = &mut stream(2);
        let mut s = rng.gen_range(0.0..p.pole_spacing);
        while s < len {
            let c0 = g.curb_offset(s, side);
            let (q, _) = pl.at(s, sg * (c0 + 0.45));
            if pl.class_at(q) == classes::SIDEWALK {
                pl.key = (s, code(2));
                pl.pole(q, rng);
            }
            s += p.pole_spacing;
        }
        // Trees just behind the sidewalk, canopies leaning over the road.
        let rng = &mut stream(3);
        let mut s = poisson_step(rng, p.trees);
        while s < len {
            let c0 = g.curb_offset(s, side);
            let (_, sw, _) = g.side_at(s, side);
            let (q, d) = pl.at(s, sg * (c0 + sw + rng.gen_range(0.6..2.2)));
            if pl.class_at(q) == classes::TERRAIN && g.crossing_at(q[0], q[1]).is_none() {
                let toward = [d[1] * sg, -d[0] * sg];
                pl.key = (s, code(3));
                pl.tree(q, toward, rng);
            }
            s += poisson_step(rng, p.trees);
        }
        // Lots of 25 m: a building, or a fence, or nothing.
        let rng = &mut stream(4);
        let mut s0 = 0.0;
        while s0 + 25.0 < len {
            let sm = s0 + 12.5;
            let c0 = g.curb_offset(sm, side).max(w + 2.3);
            let (_, sw, _) = g.side_at(sm, side);
            if rng.gen::<f64>() < p.building_probability {
                let setback = rng.gen_range(3.0..10.0);
                let depth = rng.gen_range(8.0..16.0);
                let blen = rng.gen_range(12.0..22.0);
                let height = rng.gen_range(5.0..18.0);
                let n_mid = sg * (c0 + sw + setback + depth / 2.0);
                let (q, d) = pl.at(sm, n_mid);
                let yaw = d[1].atan2(d[0]);
                let (ux, uy) = (yaw.cos(), yaw.sin());
                let corners: Vec<[f64; 2]> = [
                    (-1.0, -1.0),
                    (1.0, -1.0),
                    (1.0, 1.0),
                    (-1.0, 1.0),
                    (0.0, 1.0),
                    (0.0, -1.0),
                ]
                .iter()
                .map(|&(a, b)| {
                    let (a, b) = (a * blen / 2.0, b * depth / 2.0);
                    [q[0] + a * ux - b * uy, q[1] + a * uy + b * ux]
                })
                .collect();
                let clear = corners.iter().all(|c| {
                    let rc = g.coord(c[0], c[1]);
                    rc.n.abs() > g.curb_offset(rc.s, (rc.n > 0.0) as usize) + sw + 1.0
                        && g.crossings.iter().all(|x| {
                            let (rx, ry) = (c[0] - x.origin[0], c[1] - x.origin[1]);
                            (rx * x.main_dir[0] + ry * x.main_dir[1]).abs()
                                > x.half_width + x.sidewalk + 2.0
                        })
                });
                if clear {
                    let zmin = corners
                        .iter()
                        .map(|c| g.height(c[0], c[1]))
                        .fold(f64::INFINITY, f64::min);
                    pl.key = (s0, code(4));
                    let inst = pl.instance();
                    let colour = FACADE_COLOURS[rng.gen_range(0..FACADE_COLOURS.len())];
                    let cub = Cuboid::new(Vec3::new(
                        blen as f32 / 2.0,
                        depth as f32 / 2.0,
                        (height / 2.0 + 0.5) as f32,
                    ));
                    let pose = Pose::from_parts(
                        v3([q[0], q[1], zmin - 0.5 + height / 2.0 + 0.5]),
                        Rot3::from_rotation_z(yaw as f32),
                    );
                    pl.push(
                        ObjectShape::Cuboid(cub),
                        pose,
                        classes::BUILDING,
                        inst,
                        ObjectMaterial::Facade,
                        colour,
                    );
                }
            } else if rng.gen::<f64>() < p.fence_probability {
                pl.key = (s0, code(4));
                let inst = pl.instance();
                let mut s = s0;
                while s + 5.0 <= s0 + 25.0 {
                    let n = sg * (g.curb_offset(s + 2.5, side) + g.side_at(s + 2.5, side).1 + 0.3);
                    let (q, d) = pl.at(s + 2.5, n);
                    if pl.class_at(q) == classes::TERRAIN && g.crossing_at(q[0], q[1]).is_none() {
                        let z0 = g.height(q[0], q[1]);
                        let cub = Cuboid::new(Vec3::new(2.5, 0.025, 0.7));
                        let pose = Pose::from_parts(
                            v3([q[0], q[1], z0 + 0.6]),
                            Rot3::from_rotation_z(d[1].atan2(d[0]) as f32),
                        );
                        pl.push(
                            ObjectShape::Cuboid(cub),
                            pose,
                            classes::FENCE,
                            inst,
                            ObjectMaterial::Wood,
                            [0.42, 0.3, 0.18],
                        );
                    }
                    s += 5.0;
                }
            }
            s0 += 25.0;
        }
    }
    if let Some(offset) = p.guard_rail_offset {
        for side in 0..2 {
            pl.guard_rail(side, offset);
        }
    }
    // Cars stopped in the opposite lane (the outer one of the left-hand carriageway).
    let rng = &mut crate::route::stream(seed, 99);
    let mut s = poisson_step(rng, p.oncoming_cars);
    while s < len - 5.0 {
        let (q, d) = pl.at(s, g.lane_centre(0));
        let yaw = d[1].atan2(d[0]) + std::f64::consts::PI;
        pl.key = (s, 1000);
        pl.car(q, yaw, rng);
        s += poisson_step(rng, p.oncoming_cars);
    }
    pl.finish()
}
