//! `roadlabel simulate`: write a procedural drive (lidar scans with per-point classes, camera
//! images, road masks, calibration and poses) in the KITTI odometry layout.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result};

/// Simulate a drive with ground truth for both lidar and camera.
#[derive(clap::Args)]
#[command(
    after_help = "Examples:\n  roadlabel simulate --out sim --frames 20\n  \
roadlabel simulate --out sim16 --frames 50 --sensor vlp-16 --seed 3\n  \
roadlabel simulate --out sim --scene sim/sequences/00/scene.toml   (re-run a recorded scene)\n  \
roadlabel simulate --out hw --family highway --seed 200 --sensor vlp-32c --frames 4\n  \
roadlabel simulate --out u --family urban --seed 3 --mount-height 1.3 --tilt-deg 0 --zero-intensity\n  \
roadlabel simulate --out hw --family highway --seed 100 --frames 20 --moving-cars 4\n\n\
Sensors: hdl-64e (default), vlp-16, vlp-32c, os1-64, os1-128, rs-helios-32, pandar64, hdl-32e.\n\
Families: urban, highway, rural, offroad, hills (each draws its road, sides, objects and the\n\
lidar mount, 1.2-2.2 m high and tilted up to 5 degrees, from the seed; see docs/protocol.md).\n\
Writes OUT/sequences/00/{velodyne,labels,image_2,gt_road}/NNNNNN.*, calib.txt, poses.txt,\n\
times.txt, scene.toml (every parameter used), stats.json, and OUT/poses/00.txt (the poses\n\
where KITTI odometry tools such as kiss-icp look for them)."
)]
pub struct Args {
    /// Output folder (gets `sequences/00/...`).
    #[arg(long)]
    pub out: PathBuf,
    /// Number of frames (default: the scene file's, else 10).
    #[arg(long)]
    pub frames: Option<usize>,
    /// Seed of the scene and of every noise (default: the scene file's, else 0).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Lidar preset (default: the scene file's, else hdl-64e).
    #[arg(long, value_parser = super::sensor_name)]
    pub sensor: Option<String>,
    /// Image size WxH in pixels (default: the scene file's, else 640x192).
    #[arg(long, value_parser = parse_size)]
    pub image: Option<(u32, u32)>,
    /// Scene file (TOML, as written to scene.toml); flags override its values.
    #[arg(long, conflicts_with = "family")]
    pub scene: Option<PathBuf>,
    /// Scene family: its scene for the seed (road, sides, objects and lidar mount drawn from
    /// the family's ranges); flags override its values.
    #[arg(long, value_parser = clap::builder::PossibleValuesParser::new(simulate::FAMILY_NAMES))]
    pub family: Option<String>,
    /// Lidar height above the road, metres (default: the family's draw, the scene file's, else 1.73).
    #[arg(long)]
    pub mount_height: Option<f64>,
    /// Lidar pitch (nose down positive), degrees; also sets the roll to 0 (default: the
    /// family's draw, the scene file's, else 0).
    #[arg(long, allow_hyphen_values = true)]
    pub tilt_deg: Option<f64>,
    /// Lidar roll (left side up positive), degrees (default: the family's draw, the scene
    /// file's, else 0; with --tilt-deg, 0).
    #[arg(long, allow_hyphen_values = true)]
    pub roll_deg: Option<f64>,
    /// Write every intensity as 0 (as from sensors or converters that drop the channel).
    #[arg(long)]
    pub zero_intensity: bool,
    /// Vehicles driving along the road (moving between frames), per 100 m of road; their
    /// points are SemanticKITTI moving-car (252). Default: the scene file's, else none.
    #[arg(long, value_name = "PER_100M")]
    pub moving_cars: Option<f64>,
}

fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("image size `{s}` must be WxH, e.g. 640x192"))?;
    let w = w
        .trim()
        .parse::<u32>()
        .map_err(|e| format!("image width `{w}`: {e}"))?;
    let h = h
        .trim()
        .parse::<u32>()
        .map_err(|e| format!("image height `{h}`: {e}"))?;
    Ok((w, h))
}

/// Run the subcommand.
pub fn run(args: Args) -> Result<()> {
    let mut p = match (&args.scene, &args.family) {
        (Some(f), _) => simulate::SceneParams::from_toml_file(f)?,
        (None, Some(name)) => simulate::Family::by_name(name)?.params(args.seed.unwrap_or(0))?,
        (None, None) => simulate::SceneParams::default(),
    };
    if let Some(h) = args.mount_height {
        p.lidar.mount_height = h;
    }
    if let Some(t) = args.tilt_deg {
        p.lidar.tilt_deg = t;
        p.lidar.roll_deg = 0.0;
    }
    if let Some(r) = args.roll_deg {
        p.lidar.roll_deg = r;
    }
    if args.zero_intensity {
        p.lidar.zero_intensity = true;
    }
    if let Some(m) = args.moving_cars {
        p.objects.moving_cars = m;
    }
    if let Some(n) = args.frames {
        p.frames = n;
    }
    if let Some(s) = args.seed {
        p.seed = s;
    }
    if let Some(s) = &args.sensor {
        if *s != p.lidar.sensor {
            // The preset's tables replace any the scene file carried for another sensor.
            p.lidar.sensor = s.clone();
            p.lidar.elevations_deg = None;
            p.lidar.azimuth_steps = None;
            p.lidar.max_range = None;
            p.lidar.range_noise = None;
        }
    }
    if let Some((w, h)) = args.image {
        if (w, h) != (p.camera.width, p.camera.height) {
            p.camera.width = w;
            p.camera.height = h;
            p.camera.intrinsics = None;
        }
    }
    let p = p.resolved()?;
    let _lock = crate::fsutil::lock_folder(&args.out)?;
    let pb = crate::ui::progress(p.frames as u64, "simulate");
    let t0 = Instant::now();
    let stats = simulate::write_sequence(&p, &args.out, &|| pb.inc(1))
        .with_context(|| format!("simulating into {}", args.out.display()))?;
    pb.finish_and_clear();
    let dt = t0.elapsed().as_secs_f64();
    let n = stats.len().max(1) as f64;
    let mean =
        |f: fn(&simulate::FrameStats) -> usize| stats.iter().map(f).sum::<usize>() as f64 / n;
    let family = p
        .family
        .as_ref()
        .map(|f| format!(", family {f}"))
        .unwrap_or_default();
    println!(
        "wrote {} frames ({}{family}, {}x{}) to {} in {:.1} s ({:.2} frames/s)",
        stats.len(),
        p.lidar.sensor,
        p.camera.width,
        p.camera.height,
        args.out.join("sequences/00").display(),
        dt,
        stats.len() as f64 / dt.max(1e-9)
    );
    println!(
        "per frame: {:.0} points, {:.0} in the image, {:.1}% road, {:.1}% of pixels road",
        mean(|s| s.points),
        mean(|s| s.points_in_image),
        100.0 * mean(|s| s.road_points + s.marking_points) / mean(|s| s.points).max(1.0),
        100.0 * mean(|s| s.road_pixels) / (p.camera.width as f64 * p.camera.height as f64)
    );
    Ok(())
}
