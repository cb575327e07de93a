//! The camera image of a frame, rendered by ray casting the same scene the lidar sees:
//! per-material colour and texture, sun and sky light with cast shadows, exposure and sensor
//! noise; and the dense ground-truth road mask (255 where the pixel's ray first meets road or
//! lane marking, 0 elsewhere).

use autolabel::classes;
use image::{GrayImage, RgbImage};
use nalgebra::Vector3;

use crate::camera::CameraModel;
use crate::ground::GroundMaterial;
use crate::noise;
use crate::objects::ObjectMaterial;
use crate::scene::{Hit, Scene, Surface};

/// The rendered image and the road mask of one frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Rendered {
    /// Colour image (sRGB, 8 bits).
    pub image: RgbImage,
    /// Road mask: 255 road or lane marking, 128 parking bay (void: the project's road protocol,
    /// as SemanticKITTI's, leaves parking unscored), 0 anything else.
    pub road_mask: GrayImage,
}

/// Albedo (linear RGB) of a hit, with texture.
fn albedo(scene: &Scene, hit: &Hit) -> [f64; 3] {
    let seed = scene.params.seed;
    let p = hit.point;
    let sp = |cell: f64, salt: u64| noise::speckle3(seed ^ salt, p, cell) - 0.5;
    let grey = |v: f64| [v, v, v];
    let mul = |c: [f64; 3], f: f64| [c[0] * f, c[1] * f, c[2] * f];
    match hit.surface {
        Surface::Ground(m) => match m {
            GroundMaterial::Asphalt => {
                let f = 1.0 + 0.18 * noise::fbm2(seed ^ 11, p[0], p[1], 3.0) + 0.35 * sp(0.03, 12);
                mul([0.2, 0.2, 0.21], f)
            }
            GroundMaterial::Paint => mul(
                grey(0.8),
                1.0 + 0.12 * sp(0.04, 13) + 0.1 * noise::fbm2(seed ^ 14, p[0], p[1], 1.0),
            ),
            GroundMaterial::ParkingAsphalt => {
                let f = 1.0 + 0.25 * noise::fbm2(seed ^ 15, p[0], p[1], 1.5) + 0.3 * sp(0.04, 16);
                mul([0.3, 0.28, 0.26], f)
            }
            GroundMaterial::Concrete => {
                let joint = |c: f64| (c / 0.6).rem_euclid(1.0) < 0.05;
                let j = if joint(p[0]) || joint(p[1]) { 0.7 } else { 1.0 };
                let face = if hit.normal[2] < 0.7 { 0.8 } else { 1.0 };
                mul(
                    grey(0.48),
                    j * face
                        * (1.0
                            + 0.2 * sp(0.02, 17)
                            + 0.08 * noise::fbm2(seed ^ 18, p[0], p[1], 2.0)),
                )
            }
            GroundMaterial::Gravel => {
                let f = 1.0 + 0.3 * noise::fbm2(seed ^ 22, p[0], p[1], 0.8) + 0.45 * sp(0.03, 23);
                mul([0.36, 0.32, 0.27], f)
            }
            GroundMaterial::Grass => {
                let soil = noise::fbm2(seed ^ 19, p[0], p[1], 6.0) > 0.35;
                let base = if soil {
                    [0.28, 0.22, 0.15]
                } else {
                    [0.14, 0.27, 0.07]
                };
                mul(
                    base,
                    1.0 + 0.35 * noise::fbm2(seed ^ 20, p[0], p[1], 1.2) + 0.5 * sp(0.05, 21),
                )
            }
        },
        Surface::Object(i) => {
            let ob = &scene.objects.items[i];
            let c = ob.colour.map(|v| v as f64);
            match ob.material {
                ObjectMaterial::Facade => {
                    let q = ob.pose.inverse_transform_point(parry3d::math::Vec3::new(
                        p[0] as f32,
                        p[1] as f32,
                        p[2] as f32,
                    ));
                    let along = if hit.normal[0].abs() + hit.normal[1].abs() > 0.0 {
                        (q.x + q.y) as f64
                    } else {
                        0.0
                    };
                    let (fa, fz) = (
                        (along / 3.0).rem_euclid(1.0),
                        ((q.z as f64) / 3.2).rem_euclid(1.0),
                    );
                    let window = hit.normal[2].abs() < 0.5
                        && (0.25..0.75).contains(&fa)
                        && (0.35..0.8).contains(&fz);
                    if window {
                        [0.06, 0.07, 0.09]
                    } else {
                        mul(c, 1.0 + 0.15 * sp(0.1, 22))
                    }
                }
                ObjectMaterial::Foliage => mul(c, 0.6 + 1.0 * (sp(0.2, 23) + 0.5)),
                ObjectMaterial::Bark => mul(c, 1.0 + 0.4 * sp(0.05, 24)),
                ObjectMaterial::Wood => {
                    let q = ob.pose.inverse_transform_point(parry3d::math::Vec3::new(
                        p[0] as f32,
                        p[1] as f32,
                        p[2] as f32,
                    ));
                    let slat = if ((q.x as f64) / 0.15).rem_euclid(1.0) < 0.12 {
                        0.5
                    } else {
                        1.0
                    };
                    mul(c, slat * (1.0 + 0.2 * sp(0.05, 25)))
                }
                _ => mul(c, 1.0 + 0.08 * sp(0.1, 26)),
            }
        }
    }
}

fn sky(d: &[f64; 3]) -> [f64; 3] {
    let e = d[2].clamp(0.0, 1.0).sqrt();
    [0.75 - 0.35 * e, 0.8 - 0.25 * e, 0.88 - 0.06 * e]
}

/// Linear to 8-bit sRGB-like (gamma 2.2).
#[inline]
fn encode(v: f64) -> u8 {
    (v.clamp(0.0, 1.0).powf(1.0 / 2.2) * 255.0 + 0.5) as u8
}

/// Render frame `frame` of the scene through `cam`.
pub fn render(scene: &Scene, cam: &CameraModel, frame: usize) -> Rendered {
    let scene = &*scene.at_frame(frame);
    let r = &scene.params.render;
    let (w, h) = (cam.camera.width, cam.camera.height);
    let world_from_cam = scene.lidar_pose(frame) * cam.lidar_from_cam;
    let rot = world_from_cam.rotation.to_rotation_matrix();
    let o = world_from_cam.translation.vector;
    let origin = [o.x, o.y, o.z];
    let (se, ce) = r.sun_elevation_deg.to_radians().sin_cos();
    let (sa, ca) = r.sun_azimuth_deg.to_radians().sin_cos();
    let sun = [ce * ca, ce * sa, se];
    let seed = noise::key(scene.params.seed, 0xca3e, frame as u64, 0);
    let gain = 0.5 * (1.0 + r.exposure_noise * noise::normal(seed)).max(0.2);
    let mut image = RgbImage::new(w, h);
    let mut mask = GrayImage::new(w, h);
    for row in 0..h {
        for col in 0..w {
            let dc = cam.ray_dir(col as f64, row as f64);
            let dw: Vector3<f64> = rot * dc;
            let d = [dw.x, dw.y, dw.z];
            let colour = match scene.cast(origin, d, 0.05, r.max_distance, true) {
                Some(hit) => {
                    if hit.class == classes::ROAD || hit.class == classes::LANE_MARKING {
                        mask.put_pixel(col, row, image::Luma([255]));
                    } else if hit.class == classes::PARKING {
                        mask.put_pixel(col, row, image::Luma([128]));
                    }
                    let a = albedo(scene, &hit);
                    let n = hit.normal;
                    // Normals face the camera.
                    let facing = if n[0] * d[0] + n[1] * d[1] + n[2] * d[2] > 0.0 {
                        -1.0
                    } else {
                        1.0
                    };
                    let n = n.map(|v| v * facing);
                    let ndl = n[0] * sun[0] + n[1] * sun[1] + n[2] * sun[2];
                    let mut direct = 0.0;
                    if ndl > 0.0 {
                        let lit = !r.shadows || {
                            let q = [
                                hit.point[0] + n[0] * 0.02,
                                hit.point[1] + n[1] * 0.02,
                                hit.point[2] + n[2] * 0.02,
                            ];
                            !scene.objects.blocked(q, sun, 200.0)
                        };
                        if lit {
                            direct = r.sun_strength * ndl;
                        }
                    }
                    let ambient = 0.55 + 0.45 * n[2].max(-1.0);
                    let light = [
                        ambient * 0.9 + direct,
                        ambient * 0.95 + direct * 0.97,
                        ambient * 1.05 + direct * 0.9,
                    ];
                    let fog = (-hit.t / 400.0).exp();
                    let s = sky(&d);
                    [0, 1, 2].map(|c| (a[c] * light[c] * gain) * fog + s[c] * 0.9 * (1.0 - fog))
                }
                None => sky(&d).map(|v| v * 0.9),
            };
            let k = noise::key(seed, row as u64, col as u64, 1);
            let px = [0u64, 1, 2]
                .map(|c| encode(colour[c as usize] + r.pixel_noise * noise::normal(k ^ (c + 7))));
            image.put_pixel(col, row, image::Rgb(px));
        }
    }
    Rendered {
        image,
        road_mask: mask,
    }
}
