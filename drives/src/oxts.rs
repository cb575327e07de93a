//! KITTI raw OXTS (GPS / IMU) records to poses: `oxts/data/<frame>.txt` holds one line of 30
//! numbers per frame, of which the first six are latitude and longitude (degrees), altitude
//! (metres) and roll, pitch, yaw (radians) of the IMU.
//!
//! The conversion is the KITTI raw development kit's (`convertOxtsToPose`, described in Geiger
//! et al., "Vision meets Robotics: The KITTI Dataset", IJRR 2013): a Mercator projection whose
//! scale is fixed by the first frame's latitude, `x = s r lon`, `y = s r ln tan(pi/4 + lat/2)`
//! with `s = cos(lat_0)` and the earth radius `r = 6378137 m`, `z = alt`, and the rotation
//! `R = Rz(yaw) Ry(pitch) Rx(roll)`. That gives the IMU's pose in a local east-north-up
//! frame; the lidar's pose is `T_world_imu * T_velo_imu^-1` with `calib_imu_to_velo.txt`.

use std::path::Path;

use nalgebra::{Matrix4, Rotation3, Vector3};

use crate::error::DriveError;

/// Earth radius of the development kit's Mercator projection, metres.
const EARTH_RADIUS_M: f64 = 6_378_137.0;

/// The first six numbers of one OXTS record: lat, lon (degrees), alt (m), roll, pitch, yaw (rad).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OxtsPacket {
    /// Latitude, degrees.
    pub lat_deg: f64,
    /// Longitude, degrees.
    pub lon_deg: f64,
    /// Altitude, metres.
    pub alt_m: f64,
    /// Roll, pitch, yaw of the IMU, radians.
    pub rpy: [f64; 3],
}

/// Read one OXTS record file (one line of at least six numbers; KITTI writes 30).
pub fn read_packet(path: &Path) -> Result<OxtsPacket, DriveError> {
    let text = std::fs::read_to_string(path).map_err(|e| DriveError::io(path, e))?;
    let line = text.lines().find(|l| !l.trim().is_empty()).unwrap_or("");
    let v: Vec<f64> = line
        .split_whitespace()
        .take(6)
        .map(|t| {
            t.parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| DriveError::invalid(path, format!("`{t}` is not a finite number")))
        })
        .collect::<Result<_, _>>()?;
    if v.len() < 6 {
        return Err(DriveError::invalid(
            path,
            format!(
                "an OXTS record needs lat lon alt roll pitch yaw, found {} numbers",
                v.len()
            ),
        ));
    }
    if v[0].abs() > 90.0 || v[1].abs() > 180.0 {
        return Err(DriveError::invalid(
            path,
            format!("latitude {} / longitude {} out of range", v[0], v[1]),
        ));
    }
    Ok(OxtsPacket {
        lat_deg: v[0],
        lon_deg: v[1],
        alt_m: v[2],
        rpy: [v[3], v[4], v[5]],
    })
}

/// The IMU's pose (IMU to the local Mercator frame) of each packet, the Mercator scale fixed
/// by the first packet's latitude.
pub fn imu_poses(packets: &[OxtsPacket]) -> Vec<Matrix4<f64>> {
    let Some(first) = packets.first() else {
        return Vec::new();
    };
    let scale = first.lat_deg.to_radians().cos();
    packets
        .iter()
        .map(|p| {
            let x = scale * EARTH_RADIUS_M * p.lon_deg.to_radians();
            let y = scale
                * EARTH_RADIUS_M
                * (std::f64::consts::FRAC_PI_4 + p.lat_deg.to_radians() / 2.0)
                    .tan()
                    .ln();
            let [roll, pitch, yaw] = p.rpy;
            let r = Rotation3::from_axis_angle(&Vector3::z_axis(), yaw)
                * Rotation3::from_axis_angle(&Vector3::y_axis(), pitch)
                * Rotation3::from_axis_angle(&Vector3::x_axis(), roll);
            let mut m = Matrix4::identity();
            m.fixed_view_mut::<3, 3>(0, 0).copy_from(r.matrix());
            m.fixed_view_mut::<3, 1>(0, 3)
                .copy_from(&Vector3::new(x, y, p.alt_m));
            m
        })
        .collect()
}

/// The lidar's world pose per frame from the OXTS files `oxts_dir/<name>.txt` of the frames
/// named, and `T_velo_imu` (`calib_imu_to_velo.txt`, a checked rigid transform). A missing
/// or malformed record is an error naming its file.
pub fn lidar_world_poses(
    oxts_dir: &Path,
    names: &[&str],
    t_velo_imu: &Matrix4<f64>,
) -> Result<Vec<Matrix4<f64>>, DriveError> {
    let packets: Vec<OxtsPacket> = names
        .iter()
        .map(|n| read_packet(&oxts_dir.join(format!("{n}.txt"))))
        .collect::<Result<_, _>>()?;
    // A rigid transform (calib checked its rotation): inverted as an isometry, never fails.
    let t_imu_velo = crate::poses::isometry(t_velo_imu)
        .inverse()
        .to_homogeneous();
    Ok(imu_poses(&packets)
        .into_iter()
        .map(|w| w * t_imu_velo)
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_pose_is_the_rotation_at_the_mercator_origin() {
        // Latitude 0: scale 1, y = r ln tan(pi/4) = 0; longitude 1 degree: x = r pi / 180.
        let p = OxtsPacket {
            lat_deg: 0.0,
            lon_deg: 1.0,
            alt_m: 5.0,
            rpy: [0.0, 0.0, std::f64::consts::FRAC_PI_2],
        };
        let m = imu_poses(&[p])[0];
        assert!((m[(0, 3)] - EARTH_RADIUS_M * std::f64::consts::PI / 180.0).abs() < 1e-6);
        assert!(m[(1, 3)].abs() < 1e-9);
        assert!((m[(2, 3)] - 5.0).abs() < 1e-12);
        // Yaw 90 degrees: the IMU's x axis points north (+y).
        assert!((m[(1, 0)] - 1.0).abs() < 1e-12 && m[(0, 0)].abs() < 1e-12);
    }

    #[test]
    fn bad_records_name_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let f = dir.path().join("0000000000.txt");
        std::fs::write(&f, "49.0 8.4 116.4 0.03\n").unwrap();
        let e = read_packet(&f).unwrap_err().to_string();
        assert!(
            e.contains("0000000000.txt") && e.contains("found 4 numbers"),
            "{e}"
        );
        std::fs::write(&f, "49.0 8.4 nan 0 0 0\n").unwrap();
        let e = read_packet(&f).unwrap_err().to_string();
        assert!(e.contains("`nan` is not a finite number"), "{e}");
        std::fs::write(&f, "149.0 8.4 1 0 0 0\n").unwrap();
        assert!(read_packet(&f).is_err());
    }
}
