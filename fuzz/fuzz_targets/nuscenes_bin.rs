//! Fuzz `autolabel::io::nuscenes::parse_pcd_bin`: any input must give `Ok` or `Err`, never a panic, and an
//! `Ok` cloud must have one value per point in every field.
#![no_main]

use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    if let Ok(out) = autolabel::io::nuscenes::parse_pcd_bin(Path::new("fuzz"), data) {
        check(out);
    }
});

fn check<T: Checked>(out: T) {
    assert!(out.consistent());
}

trait Checked {
    fn consistent(&self) -> bool;
}
impl Checked for autolabel::PointCloud {
    fn consistent(&self) -> bool {
        self.is_consistent()
    }
}
impl Checked for Vec<u32> {
    fn consistent(&self) -> bool {
        true
    }
}
impl Checked for (autolabel::PointCloud, Option<Vec<u32>>) {
    fn consistent(&self) -> bool {
        self.0.is_consistent() && self.1.as_ref().is_none_or(|l| l.len() == self.0.len())
    }
}
