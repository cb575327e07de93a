//! Sensor presets: named constructors of [`LabelParams`], the same values as the files in
//! `autolabel/presets/<name>.toml`.
//!
//! What changes between sensors: the mount height (typical for the dataset or vehicle), the
//! angular spacing of the rings that hit the ground (sets the fine cells' radial size), the
//! number of fine sectors (horizontal resolution) and the range limits. The HDL-64E values are
//! the defaults, but for the range: every preset labels out to its sensor's datasheet range
//! (HDL-64E and OS1 120 m, VLP-16 and HDL-32E 100 m, RS-Helios-32 150 m, VLP-32C and Pandar64
//! 200 m) with one more coarse zone beyond the defaults' 80 m, where a simulated VLP-32C
//! highway scan (tuning seed 100) holds 9 % of its ground returns. Ring spacings are those of
//! the sensors' lower beams (datasheets): HDL-64E 0.42 deg (lower block 1/2, upper 1/3),
//! HDL-32E 1.33, VLP-16 2.0, VLP-32C about 1.0 below the horizon band, OS1-64 0.7 (45 deg over
//! 64), OS1-128 0.35, RS-Helios-32 about 2.0 below -10 deg, Pandar64 1.0 outside its dense
//! band.

use super::params::{LabelError, LabelParams, Zone};

/// Names of the presets, as accepted by [`preset`].
pub const PRESET_NAMES: [&str; 8] = [
    "hdl-64e",
    "vlp-16",
    "vlp-32c",
    "os1-64",
    "os1-128",
    "rs-helios-32",
    "pandar64",
    "hdl-32e",
];

fn with(height_m: f32, ring_spacing_deg: f32, fine_sectors: u32, max_range_m: f32) -> LabelParams {
    let mut p = LabelParams::default();
    p.mount.height_m = height_m;
    p.zones.ring_spacing_deg = ring_spacing_deg;
    p.zones.fine_sectors = fine_sectors;
    reach(&mut p, max_range_m);
    p
}

/// Label out to the sensor's range, `max_range_m` (its datasheet range): beyond the
/// default zones' 80 m, one more coarse zone of rings about 20 m deep.
fn reach(p: &mut LabelParams, max_range_m: f32) {
    p.preprocess.max_range_m = max_range_m;
    let zones = &mut p.zones.zones;
    let last = zones.last().map_or(0.0, |z| z.outer_m);
    if max_range_m > last {
        zones.push(Zone {
            outer_m: max_range_m,
            rings: ((max_range_m - last) / FAR_RING_M).ceil().max(1.0) as u32,
            sectors: FAR_SECTORS,
        });
    } else if let Some(z) = zones.last_mut() {
        z.outer_m = max_range_m;
    }
}

/// Depth of the far zone's rings, metres.
const FAR_RING_M: f32 = 20.0;
/// Sectors of the far zone (as the default zones' last).
const FAR_SECTORS: u32 = 32;

/// Velodyne HDL-64E on the KITTI car (the default).
pub fn hdl_64e() -> LabelParams {
    let mut p = LabelParams::default();
    reach(&mut p, 120.0);
    p
}

/// Velodyne VLP-16 (16 beams, 2 degrees apart), roof mount about 1.8 m.
pub fn vlp_16() -> LabelParams {
    let mut p = with(1.8, 2.0, 240, 100.0);
    p.grow.max_gap_cells = 4;
    p
}

/// Velodyne VLP-32C beam elevations (user manual table), degrees.
pub const VLP32C_BEAMS_DEG: [f64; 32] = [
    -25.0, -15.639, -11.31, -8.843, -7.254, -6.148, -5.333, -4.667, -4.0, -3.667, -3.333, -3.0,
    -2.667, -2.333, -2.0, -1.667, -1.333, -1.0, -0.667, -0.333, 0.0, 0.333, 0.667, 1.0, 1.333,
    1.667, 2.333, 3.333, 4.667, 7.0, 10.333, 15.0,
];

/// Hesai Pandar64 beam elevations (angle correction file), degrees.
pub const PANDAR64_BEAMS_DEG: [f64; 64] = [
    14.882, 11.032, 8.059, 5.057, 3.04, 2.028, 1.86, 1.688, 1.522, 1.351, 1.184, 1.013, 0.846,
    0.675, 0.508, 0.337, 0.169, 0.0, -0.169, -0.337, -0.508, -0.675, -0.845, -1.013, -1.184,
    -1.351, -1.522, -1.688, -1.86, -2.028, -2.198, -2.365, -2.536, -2.7, -2.873, -3.04, -3.21,
    -3.375, -3.548, -3.712, -3.884, -4.05, -4.221, -4.385, -4.558, -4.72, -4.892, -5.057, -5.229,
    -5.391, -5.565, -5.726, -5.898, -6.061, -7.063, -8.059, -9.06, -9.885, -11.032, -12.006,
    -12.974, -13.93, -18.889, -24.897,
];

/// Velodyne VLP-32C, roof mount about 1.8 m; uneven beams (cells follow the beam table).
pub fn vlp_32c() -> LabelParams {
    let mut p = with(1.8, 1.0, 360, 200.0);
    p.zones.beam_elevations_deg = VLP32C_BEAMS_DEG.iter().map(|&e| e as f32).collect();
    p
}

/// Ouster OS1-64 (64 beams over 45 degrees), roof mount about 1.8 m.
pub fn os1_64() -> LabelParams {
    with(1.8, 0.7, 360, 120.0)
}

/// Ouster OS1-128 (128 beams over 45 degrees), roof mount about 1.8 m.
pub fn os1_128() -> LabelParams {
    with(1.8, 0.35, 360, 120.0)
}

/// Robosense RS-Helios-32, roof mount about 1.8 m.
pub fn rs_helios_32() -> LabelParams {
    with(1.8, 2.0, 360, 150.0)
}

/// Hesai Pandar64, roof mount about 1.8 m; uneven beams (cells follow the beam table).
pub fn pandar64() -> LabelParams {
    let mut p = with(1.8, 1.0, 360, 200.0);
    p.zones.beam_elevations_deg = PANDAR64_BEAMS_DEG.iter().map(|&e| e as f32).collect();
    p
}

/// Velodyne HDL-32E as on the nuScenes car (lidar 1.84 m above the ground).
pub fn hdl_32e() -> LabelParams {
    with(1.84, 1.33, 360, 100.0)
}

/// The preset of this name (see [`PRESET_NAMES`]).
pub fn preset(name: &str) -> Result<LabelParams, LabelError> {
    Ok(match name {
        "hdl-64e" => hdl_64e(),
        "vlp-16" => vlp_16(),
        "vlp-32c" => vlp_32c(),
        "os1-64" => os1_64(),
        "os1-128" => os1_128(),
        "rs-helios-32" => rs_helios_32(),
        "pandar64" => pandar64(),
        "hdl-32e" => hdl_32e(),
        other => return Err(LabelError::UnknownPreset(other.to_string())),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_preset_validates_and_matches_its_file() {
        let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/presets");
        for name in PRESET_NAMES {
            let p = preset(name).unwrap();
            p.validate().unwrap();
            let path = format!("{dir}/{name}.toml");
            if std::env::var_os("AUTOLABEL_WRITE_PRESETS").is_some() {
                std::fs::write(
                    &path,
                    format!(
                        "# Sensor preset `{name}` (generated from autolabel::label::presets).\n{}",
                        p.to_toml_string()
                    ),
                )
                .unwrap();
            }
            let from_file = LabelParams::from_toml_file(std::path::Path::new(&path)).unwrap();
            assert_eq!(from_file, p, "{path} differs from presets::{name}");
        }
        assert!(preset("hdl-65").is_err());
    }
}
