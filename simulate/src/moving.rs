//! Vehicles that move between frames: drawn once per scene (lane, start, speed, shape), each
//! frame placed where it has driven to by the frame's time. Their points carry
//! SemanticKITTI's moving-car class ([`classes::MOVING_CAR`]), so labels on them can be scored.

use autolabel::classes;
use rand::Rng;

use crate::ground::Ground;
use crate::objects::{car_parts, Object};
use crate::params::ObjectParams;
use crate::route::stream;

/// Random stream of the movers' draws (apart from every other stream of the scene).
const STREAM: u64 = 98;
/// Streams of the movers' shapes start here (one per mover).
const SHAPE_STREAM: u64 = 5000;
/// Clearance kept from both ends of the route, metres.
const END_MARGIN: f64 = 5.0;

/// One moving vehicle.
#[derive(Debug, Clone, PartialEq)]
pub struct Mover {
    /// Distance along the road at time 0, metres.
    pub s0: f64,
    /// Speed along the road, metres per second: positive with the ego (increasing `s`),
    /// negative oncoming.
    pub velocity: f64,
    /// Lateral offset from the centreline, metres (positive left).
    pub n: f64,
    /// Instance id of its points.
    pub instance: u16,
    /// Stream of its shape.
    shape_stream: u64,
}

/// Draw the movers of a scene: a Poisson process along the road with `p.moving_cars` per
/// 100 m; each is oncoming (left carriageway, any lane) or, where the road has more than
/// one lane each way, drives with the ego on a lane other than `ego_lane`.
pub fn place(g: &Ground, p: &ObjectParams, lanes: u32, ego_lane: u32, seed: u64) -> Vec<Mover> {
    if p.moving_cars <= 0.0 {
        return Vec::new();
    }
    let rng = &mut stream(seed, STREAM);
    let len = g.route.length();
    let step =
        |rng: &mut rand_chacha::ChaCha8Rng| -(1.0 - rng.gen::<f64>()).ln() * 100.0 / p.moving_cars;
    let same_lanes: Vec<u32> = (0..lanes).filter(|&l| l != ego_lane).collect();
    let mut out = Vec::new();
    let mut s = step(rng);
    while s < len - END_MARGIN {
        let oncoming = same_lanes.is_empty() || rng.gen::<f64>() < 0.5;
        let speed = rng.gen_range(p.moving_speed[0]..=p.moving_speed[1]);
        let n = if oncoming {
            g.lane_centre(rng.gen_range(0..lanes))
        } else {
            -g.lane_centre(same_lanes[rng.gen_range(0..same_lanes.len())])
        };
        let k = out.len() as u64;
        out.push(Mover {
            s0: s,
            velocity: if oncoming { -speed } else { speed },
            n,
            instance: (k % 65535) as u16 + 1,
            shape_stream: SHAPE_STREAM + k,
        });
        s += step(rng);
    }
    out
}

/// The parts of every mover at time `t` (seconds), those still on the route.
pub fn parts_at(g: &Ground, movers: &[Mover], seed: u64, t: f64) -> Vec<Object> {
    let len = g.route.length();
    let mut items = Vec::new();
    for m in movers {
        let s = m.s0 + m.velocity * t;
        if !(END_MARGIN..=len - END_MARGIN).contains(&s) {
            continue;
        }
        let (c, d, _) = g.route.at(s);
        let q = [c[0] - d[1] * m.n, c[1] + d[0] * m.n];
        let mut yaw = d[1].atan2(d[0]);
        if m.velocity < 0.0 {
            yaw += std::f64::consts::PI;
        }
        let rng = &mut stream(seed, m.shape_stream);
        items.extend(car_parts(g, q, yaw, classes::MOVING_CAR, m.instance, rng));
    }
    items
}
