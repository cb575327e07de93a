//! [`read_scan`]: one scan file of any supported format, and frame names from file names.

use std::path::Path;

use autolabel::PointCloud;

use crate::error::DriveError;
use crate::layout::is_las;

/// Read a scan file: KITTI `.bin`, nuScenes `.pcd.bin`, PLY, PCD (autolabel's readers) or
/// LAS / LAZ ([`crate::las`]).
pub fn read_scan(path: &Path) -> Result<PointCloud, DriveError> {
    if is_las(path) {
        crate::las::read(path)
    } else {
        Ok(autolabel::read_cloud(path)?)
    }
}

/// The extensions a frame name drops, longest first.
const SCAN_EXTS: [&str; 6] = [".pcd.bin", ".bin", ".ply", ".pcd", ".las", ".laz"];

/// Frame name of a scan file: its name without the scan extension (the whole name when it
/// has none of them).
pub fn frame_name(path: &Path) -> String {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().to_string())
        .unwrap_or_default();
    strip_scan_ext(&name).unwrap_or(&name).to_string()
}

/// `name` without its scan extension, or `None` when it has none.
pub fn strip_scan_ext(name: &str) -> Option<&str> {
    SCAN_EXTS.iter().find_map(|ext| name.strip_suffix(ext))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scan_extensions_are_stripped_longest_first() {
        assert_eq!(strip_scan_ext("000001.bin"), Some("000001"));
        assert_eq!(
            strip_scan_ext("n015__LIDAR_TOP__1.pcd.bin"),
            Some("n015__LIDAR_TOP__1")
        );
        assert_eq!(strip_scan_ext("a.ply"), Some("a"));
        assert_eq!(strip_scan_ext("notes.txt"), None);
    }
}
