//! SemanticKITTI class ids (the low 16 bits of a `.label` entry).
//!
//! The labeller writes [`ROAD`], [`OTHER_GROUND`], [`NOT_GROUND`] and [`UNKNOWN`]; ground
//! truth uses the full SemanticKITTI list, of which the ids the tool needs are named here.

/// Not labelled / not confident. The trainer ignores these points.
pub const UNKNOWN: u16 = 0;
/// Outlier (ground truth only).
pub const OUTLIER: u16 = 1;
/// Car.
pub const CAR: u16 = 10;
/// Person.
pub const PERSON: u16 = 30;
/// Road surface.
pub const ROAD: u16 = 40;
/// Parking area.
pub const PARKING: u16 = 44;
/// Sidewalk.
pub const SIDEWALK: u16 = 48;
/// Ground that is neither road, parking nor sidewalk (the labeller's "ground, not road").
pub const OTHER_GROUND: u16 = 49;
/// Building.
pub const BUILDING: u16 = 50;
/// Fence.
pub const FENCE: u16 = 51;
/// Lane marking.
pub const LANE_MARKING: u16 = 60;
/// Vegetation.
pub const VEGETATION: u16 = 70;
/// Tree trunk.
pub const TRUNK: u16 = 71;
/// Terrain (grass, soil).
pub const TERRAIN: u16 = 72;
/// Pole.
pub const POLE: u16 = 80;
/// Traffic sign.
pub const TRAFFIC_SIGN: u16 = 81;
/// The labeller's "not ground" output (SemanticKITTI's "other-object").
pub const NOT_GROUND: u16 = 99;
/// Moving car (SemanticKITTI's moving classes are 252-259): the simulator's vehicles that
/// move between frames.
pub const MOVING_CAR: u16 = 252;

/// Display colour (RGB) of a class, following the SemanticKITTI colour map where it has one.
pub fn color(class: u16) -> [u8; 3] {
    match class {
        UNKNOWN => [0, 0, 0],
        OUTLIER => [255, 0, 0],
        CAR | MOVING_CAR => [100, 150, 245],
        PERSON => [255, 30, 30],
        ROAD => [255, 0, 255],
        PARKING => [255, 150, 255],
        SIDEWALK => [75, 0, 75],
        OTHER_GROUND => [175, 0, 75],
        BUILDING => [255, 200, 0],
        FENCE => [255, 120, 50],
        LANE_MARKING => [150, 255, 170],
        VEGETATION => [0, 175, 0],
        TRUNK => [135, 60, 0],
        TERRAIN => [150, 240, 80],
        POLE => [255, 240, 150],
        TRAFFIC_SIGN => [255, 0, 0],
        NOT_GROUND => [50, 255, 255],
        _ => [128, 128, 128],
    }
}

/// Whether `class` is ground in the Patchwork++ 2022 / SemanticKITTI sense: road, parking,
/// sidewalk, other ground, lane marking, terrain (vegetation is not).
#[inline]
pub fn is_ground(class: u16) -> bool {
    matches!(
        class,
        ROAD | PARKING | SIDEWALK | OTHER_GROUND | LANE_MARKING | TERRAIN
    )
}

/// The class of a raw `.label` entry (low 16 bits).
#[inline]
pub fn class_of(raw: u32) -> u16 {
    (raw & 0xFFFF) as u16
}

/// The instance of a raw `.label` entry (high 16 bits).
#[inline]
pub fn instance_of(raw: u32) -> u16 {
    (raw >> 16) as u16
}

/// A raw `.label` entry from class and instance.
#[inline]
pub fn pack(class: u16, instance: u16) -> u32 {
    (class as u32) | ((instance as u32) << 16)
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn pack_roundtrip() {
        let r = pack(ROAD, 7);
        assert_eq!(r, 40 + (7 << 16));
        assert_eq!(class_of(r), ROAD);
        assert_eq!(instance_of(r), 7);
    }
}

#[cfg(test)]
mod colour_tests {
    use super::*;

    #[test]
    fn colours_are_semantic_kittis_in_rgb() {
        // semantic-kitti-api config/semantic-kitti.yaml `color_map` lists BGR: car [245, 150,
        // 100], road [255, 0, 255], sidewalk [75, 0, 75], other-ground [75, 0, 175],
        // vegetation [0, 175, 0], terrain [80, 240, 150], other-object (99) [255, 255, 50];
        // reversed here to RGB.
        let bgr: [(u16, [u8; 3]); 7] = [
            (CAR, [245, 150, 100]),
            (ROAD, [255, 0, 255]),
            (SIDEWALK, [75, 0, 75]),
            (OTHER_GROUND, [75, 0, 175]),
            (VEGETATION, [0, 175, 0]),
            (TERRAIN, [80, 240, 150]),
            (NOT_GROUND, [255, 255, 50]),
        ];
        for (c, [b, g, r]) in bgr {
            assert_eq!(color(c), [r, g, b], "class {c}");
        }
    }
}
