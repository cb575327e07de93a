//! Fuzz the ROS 2 bag reader of `drives::mcap`: any bytes written as a `.mcap` file must open
//! as a drive or give an error, never panic; a drive that opens must read each of its scans
//! (a consistent cloud) and images or give an error.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    // The reader maps a file: each input is written to one file of this process.
    let path = std::env::temp_dir().join(format!("roadlabel-fuzz-{}.mcap", std::process::id()));
    std::fs::write(&path, data).expect("write the input");
    if let Ok(d) = drives::open(&path, &drives::OpenOptions::default()) {
        for i in 0..d.frames().len().min(8) {
            if let Ok(c) = d.read_scan(i) {
                assert!(c.is_consistent());
            }
            for cam in d.cameras() {
                let _ = d.image(i, &cam);
            }
        }
    }
});
