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

/// SemanticKITTI's colour map in RGB, every class of `semantic-kitti.yaml` (`color_map`, which
/// lists BGR): the static classes, 99 other-object and the moving classes 252..259.
const COLOURS: [(u16, [u8; 3]); 34] = [
    (UNKNOWN, [0, 0, 0]),
    (OUTLIER, [255, 0, 0]),
    (CAR, [100, 150, 245]),
    (11, [100, 230, 245]), // bicycle
    (13, [100, 80, 250]),  // bus
    (15, [30, 60, 150]),   // motorcycle
    (16, [0, 0, 255]),     // on-rails
    (18, [80, 30, 180]),   // truck
    (20, [0, 0, 255]),     // other-vehicle
    (PERSON, [255, 30, 30]),
    (31, [255, 40, 200]), // bicyclist
    (32, [150, 30, 90]),  // motorcyclist
    (ROAD, [255, 0, 255]),
    (PARKING, [255, 150, 255]),
    (SIDEWALK, [75, 0, 75]),
    (OTHER_GROUND, [175, 0, 75]),
    (BUILDING, [255, 200, 0]),
    (FENCE, [255, 120, 50]),
    (52, [255, 150, 0]), // other-structure
    (LANE_MARKING, [150, 255, 170]),
    (VEGETATION, [0, 175, 0]),
    (TRUNK, [135, 60, 0]),
    (TERRAIN, [150, 240, 80]),
    (POLE, [255, 240, 150]),
    (TRAFFIC_SIGN, [255, 0, 0]),
    (NOT_GROUND, [50, 255, 255]),
    (MOVING_CAR, [100, 150, 245]),
    (253, [255, 40, 200]), // moving-bicyclist
    (254, [255, 30, 30]),  // moving-person
    (255, [150, 30, 90]),  // moving-motorcyclist
    (256, [0, 0, 255]),    // moving-on-rails
    (257, [100, 80, 250]), // moving-bus
    (258, [80, 30, 180]),  // moving-truck
    (259, [0, 0, 255]),    // moving-other-vehicle
];

/// Grey: the colour of an id SemanticKITTI does not define.
pub const UNDEFINED_COLOUR: [u8; 3] = [128, 128, 128];

/// Display colour (RGB) of a class: SemanticKITTI's colour map for each of its 34 classes,
/// [`UNDEFINED_COLOUR`] for any other id.
pub fn color(class: u16) -> [u8; 3] {
    COLOURS
        .iter()
        .find(|(c, _)| *c == class)
        .map_or(UNDEFINED_COLOUR, |(_, rgb)| *rgb)
}

/// The ids SemanticKITTI's colour map defines, in its order.
pub fn colour_map_ids() -> impl Iterator<Item = u16> {
    COLOURS.iter().map(|(c, _)| *c)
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

    /// Every entry of `color_map` in PRBonn/semantic-kitti-api `config/semantic-kitti.yaml`,
    /// copied as the yaml lists it (BGR, "# bgr" in the file); reversed here to RGB. 99
    /// other-object is `[255, 255, 50]` there, so RGB `[50, 255, 255]` (issue 15: it was
    /// left unconverted).
    const YAML_BGR: [(u16, [u8; 3]); 34] = [
        (0, [0, 0, 0]),
        (1, [0, 0, 255]),
        (10, [245, 150, 100]),
        (11, [245, 230, 100]),
        (13, [250, 80, 100]),
        (15, [150, 60, 30]),
        (16, [255, 0, 0]),
        (18, [180, 30, 80]),
        (20, [255, 0, 0]),
        (30, [30, 30, 255]),
        (31, [200, 40, 255]),
        (32, [90, 30, 150]),
        (40, [255, 0, 255]),
        (44, [255, 150, 255]),
        (48, [75, 0, 75]),
        (49, [75, 0, 175]),
        (50, [0, 200, 255]),
        (51, [50, 120, 255]),
        (52, [0, 150, 255]),
        (60, [170, 255, 150]),
        (70, [0, 175, 0]),
        (71, [0, 60, 135]),
        (72, [80, 240, 150]),
        (80, [150, 240, 255]),
        (81, [0, 0, 255]),
        (99, [255, 255, 50]),
        (252, [245, 150, 100]),
        (256, [255, 0, 0]),
        (253, [200, 40, 255]),
        (254, [30, 30, 255]),
        (255, [90, 30, 150]),
        (257, [250, 80, 100]),
        (258, [180, 30, 80]),
        (259, [255, 0, 0]),
    ];

    #[test]
    fn every_colour_is_semantic_kittis_converted_from_bgr() {
        for (c, [b, g, r]) in YAML_BGR {
            assert_eq!(color(c), [r, g, b], "class {c}");
        }
        let mut ours: Vec<u16> = colour_map_ids().collect();
        let mut yaml: Vec<u16> = YAML_BGR.iter().map(|e| e.0).collect();
        ours.sort_unstable();
        yaml.sort_unstable();
        assert_eq!(ours, yaml, "the table has exactly the yaml's classes");
        assert_eq!(color(2), UNDEFINED_COLOUR);
        assert_eq!(color(260), UNDEFINED_COLOUR);
    }
}
