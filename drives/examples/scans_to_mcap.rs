//! Write the scans of a folder (KITTI `.bin` or any format `drives::read_scan` reads) into a
//! ROS 2 bag as `sensor_msgs/msg/PointCloud2` on `/velodyne_points`, 10 Hz, frame `velodyne`:
//! the bag side of the reading-speed comparison in BENCHMARKS.md.
//!
//! `cargo run --release -p drives --example scans_to_mcap -- SCANS_DIR OUT.mcap [zstd|none]`
//! (chunk compression, default zstd).

use drives::mcap::msgs::{self, Header};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (dir, out, compression) = match args.as_slice() {
        [d, o] => (d, o, Some(mcap::Compression::Zstd)),
        [d, o, c] if c == "zstd" => (d, o, Some(mcap::Compression::Zstd)),
        [d, o, c] if c == "none" => (d, o, None),
        _ => {
            eprintln!("usage: scans_to_mcap SCANS_DIR OUT.mcap [zstd|none]");
            std::process::exit(2);
        }
    };
    let scans = drives::kitti::list_scans(dir.as_ref())?;
    let file = std::io::BufWriter::new(std::fs::File::create(out)?);
    let mut w = mcap::WriteOptions::new()
        .compression(compression)
        .create(file)?;
    let schema = w.add_schema(msgs::POINTCLOUD2, "ros2msg", b"")?;
    let ch = w.add_channel(schema, "/velodyne_points", "cdr", &Default::default())?;
    let t0: u64 = 1_700_000_000_000_000_000;
    for (i, s) in scans.iter().enumerate() {
        let cloud = drives::read_scan(s)?;
        let t = t0 + i as u64 * 100_000_000;
        let h = Header {
            stamp_ns: t,
            frame_id: "velodyne".into(),
        };
        let m = mcap::records::MessageHeader {
            channel_id: ch,
            sequence: i as u32,
            log_time: t,
            publish_time: t,
        };
        w.write_to_known_channel(&m, &msgs::write_pointcloud2(&h, &cloud))?;
    }
    w.finish()?;
    println!("{} scans into {out}", scans.len());
    Ok(())
}
