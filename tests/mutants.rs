//! Seeded mutation smoke test (issue 14): real fixture files, each mutated a few hundred times
//! (bit flips, bytes set to 0 / 0xff / random, truncation, deleted, duplicated and inserted
//! runs of bytes, and for text files edited numbers and lines), go through the library
//! readers: every scan format, SemanticKITTI labels, every calibration format, and a small ROS 2
//! bag opened and read as a drive (index, chunks, CDR messages). A reader
//! must return `Ok` or an error, never panic, and an `Ok` cloud must be consistent (one value
//! per point in every field). The seeds are fixed, so a failure names a mutant that can be
//! made again. The fixtures are those of `tests/data`, and the real samples of
//! `../shared/data` where present (the test says when they are not).

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};

/// xorshift64*: a small seeded generator, enough to pick mutations.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

/// One mutant of `bytes`: one to three edits.
fn mutate(bytes: &[u8], rng: &mut Rng, text: bool) -> Vec<u8> {
    let mut b = bytes.to_vec();
    for _ in 0..1 + rng.below(3) {
        let n = b.len();
        let at = rng.below(n);
        match rng.below(if text { 10 } else { 8 }) {
            0 => {
                if n > 0 {
                    b[at] ^= 1 << rng.below(8)
                }
            }
            1 => {
                if n > 0 {
                    b[at] = [0u8, 0xff, rng.next() as u8][rng.below(3)]
                }
            }
            2 => b.truncate(at),
            3 => {
                let len = rng.below(64).min(n - at.min(n));
                b.drain(at..at + len);
            }
            4 => {
                let len = rng.below(64).min(n - at.min(n));
                let run: Vec<u8> = b[at..at + len].to_vec();
                b.splice(at..at, run);
            }
            5 => {
                let run: Vec<u8> = (0..1 + rng.below(16)).map(|_| rng.next() as u8).collect();
                b.splice(at..at, run);
            }
            6 => {
                // Four bytes (a float, a count) set to an extreme value.
                let v = [
                    f32::NAN.to_le_bytes(),
                    f32::INFINITY.to_le_bytes(),
                    u32::MAX.to_le_bytes(),
                    0x7f7f_ffffu32.to_le_bytes(),
                ];
                let v = v[rng.below(4)];
                for (i, x) in v.iter().enumerate() {
                    if let Some(y) = b.get_mut(at + i) {
                        *y = *x;
                    }
                }
            }
            7 => b.extend((0..rng.below(40)).map(|_| rng.next() as u8)),
            8 => {
                // A number of a text file replaced by an extreme one.
                let words = [
                    "-1",
                    "0",
                    "1e308",
                    "-1e308",
                    "nan",
                    "inf",
                    "4294967296",
                    "99999999999",
                    "1.5",
                    "x",
                ];
                let w = words[rng.below(words.len())].as_bytes();
                let end = (at..n).find(|&i| !b[i].is_ascii_digit()).unwrap_or(n);
                b.splice(at..end, w.iter().copied());
            }
            _ => {
                // A line deleted or duplicated.
                let start = b[..at]
                    .iter()
                    .rposition(|&c| c == b'\n')
                    .map_or(0, |i| i + 1);
                let end = (at..n).find(|&i| b[i] == b'\n').map_or(n, |i| i + 1);
                if rng.below(2) == 0 {
                    b.drain(start..end);
                } else {
                    let line: Vec<u8> = b[start..end].to_vec();
                    b.splice(start..start, line);
                }
            }
        }
    }
    b
}

/// A reader under test: parses the bytes of a file named `name`; `Err(msg)` when an `Ok`
/// result is inconsistent.
type Reader = fn(&Path, &[u8]) -> Result<(), String>;

fn cloud_ok(c: &autolabel::PointCloud) -> Result<(), String> {
    if c.is_consistent() {
        Ok(())
    } else {
        Err("inconsistent cloud".into())
    }
}

fn read_bin(p: &Path, b: &[u8]) -> Result<(), String> {
    autolabel::io::kitti::parse_bin(p, b).map_or(Ok(()), |c| cloud_ok(&c))
}
fn read_nuscenes(p: &Path, b: &[u8]) -> Result<(), String> {
    autolabel::io::nuscenes::parse_pcd_bin(p, b).map_or(Ok(()), |c| cloud_ok(&c))
}
fn read_pcd(p: &Path, b: &[u8]) -> Result<(), String> {
    match autolabel::io::pcd::parse_pcd(p, b) {
        Ok((c, l)) if l.as_ref().is_some_and(|l| l.len() != c.len()) => Err("labels".into()),
        Ok((c, _)) => cloud_ok(&c),
        Err(_) => Ok(()),
    }
}
fn read_ply(p: &Path, b: &[u8]) -> Result<(), String> {
    match autolabel::io::ply::parse_ply(p, b) {
        Ok((c, l)) if l.as_ref().is_some_and(|l| l.len() != c.len()) => Err("labels".into()),
        Ok((c, _)) => cloud_ok(&c),
        Err(_) => Ok(()),
    }
}
fn read_labels(p: &Path, b: &[u8]) -> Result<(), String> {
    let _ = autolabel::io::labels::parse_labels(p, b);
    Ok(())
}

/// Calibration readers take files: the mutant is written over the named file of a copy of
/// its folder, and the folder (or file) is loaded.
fn read_calib_in(target: &Path, file: &Path, b: &[u8]) -> Result<(), String> {
    std::fs::write(file, b).unwrap();
    let _ = calib::load(target);
    Ok(())
}

/// Mutated bags that still opened as a drive (the test needs some of each kind).
static BAGS_OPENED: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);

/// An MCAP bag: the mutant is written to a file and opened as a drive (index, tf chain,
/// CameraInfo), then every scan and image is read.
fn read_bag(p: &Path, b: &[u8]) -> Result<(), String> {
    std::fs::write(p, b).unwrap();
    let Ok(d) = drives::open(p, &drives::OpenOptions::default()) else {
        return Ok(());
    };
    BAGS_OPENED.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    for i in 0..d.frames().len() {
        if let Ok(c) = d.read_scan(i) {
            cloud_ok(&c)?;
        }
        for cam in d.cameras() {
            let _ = d.image(i, &cam);
        }
    }
    Ok(())
}

/// A small ROS 2 bag (200 points of the real scan, an 8 x 4 image) written by the fixtures'
/// writer (the mcap crate, zstd chunks) into `dir`.
fn small_bag(scan: &Path, dir: &Path) -> PathBuf {
    let full = autolabel::io::read_cloud(scan).unwrap();
    let keep: Vec<usize> = (0..200).collect();
    let cloud = full.select(&keep);
    let image = image::RgbImage::from_fn(8, 4, |x, y| image::Rgb([x as u8 * 30, y as u8 * 60, 7]));
    let tf = |child: &str, z: f64| drives::mcap::msgs::Transform {
        parent: "base_link".into(),
        child: child.into(),
        translation: [0.0, 0.0, z],
        rotation_xyzw: [0.0, 0.0, 0.0, 1.0],
    };
    let bag = dir.join("small.mcap");
    let content = drives::fixtures::BagContent {
        cloud: &cloud,
        image: &image,
        k: [4.0, 0.0, 4.0, 0.0, 4.0, 2.0, 0.0, 0.0, 1.0],
        tf: [tf("velodyne", 1.7), tf("cam2_optical", 1.5)],
    };
    drives::fixtures::write_bag(&bag, &content);
    let d = drives::open(&bag, &drives::OpenOptions::default()).unwrap();
    assert_eq!((d.frames().len(), d.read_scan(0).unwrap().len()), (2, 200));
    bag
}

fn shared(rel: &str) -> Option<PathBuf> {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/data")
        .join(rel);
    p.exists().then_some(p)
}

const MUTANTS_PER_FILE: u64 = 300;

/// A reader under test with what it captures: the file's path (for messages) and its bytes.
type ReadFn<'a> = &'a dyn Fn(&Path, &[u8]) -> Result<(), String>;

/// Runs every mutant of `file` through `read`; returns the failures (panics or inconsistent
/// results), each with its seed.
fn run_file(file: &Path, read: ReadFn, text: bool) -> Vec<String> {
    let bytes = std::fs::read(file).unwrap();
    let mut bad = Vec::new();
    for seed in 1..=MUTANTS_PER_FILE {
        let mut rng = Rng(seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) | 1);
        let m = mutate(&bytes, &mut rng, text);
        match catch_unwind(AssertUnwindSafe(|| read(file, &m))) {
            Ok(Ok(())) => {}
            Ok(Err(e)) => bad.push(format!("{} seed {seed}: {e}", file.display())),
            Err(_) => bad.push(format!("{} seed {seed}: panicked", file.display())),
        }
    }
    bad
}

#[test]
fn mutated_real_files_never_panic_a_reader() {
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data");
    let mut jobs: Vec<(PathBuf, Reader, bool)> = vec![
        (data.join("seq/velodyne/000000.bin"), read_bin, false),
        (data.join("seq/labels/000000.label"), read_labels, false),
    ];
    for f in std::fs::read_dir(data.join("pcd")).unwrap() {
        jobs.push((f.unwrap().path(), read_pcd, true));
    }
    for f in std::fs::read_dir(data.join("ply")).unwrap() {
        jobs.push((f.unwrap().path(), read_ply, true));
    }
    match shared("nuscenes") {
        Some(d) => {
            let f = std::fs::read_dir(d)
                .unwrap()
                .map(|e| e.unwrap().path())
                .find(|p| p.to_string_lossy().ends_with(".pcd.bin"))
                .unwrap();
            jobs.push((f, read_nuscenes, false));
        }
        None => eprintln!("skipped: ../shared/data not found (nuScenes scan)"),
    }
    let hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    let mut bad = Vec::new();
    let mut mutants = 0;
    for (file, read, text) in &jobs {
        // Scans are large: mutate a prefix of a few thousand points' worth, as the fuzz
        // targets do, so that each mutant stays quick.
        let bytes = std::fs::read(file).unwrap();
        let tmp = tempfile::tempdir().unwrap();
        let small = tmp.path().join(file.file_name().unwrap());
        std::fs::write(&small, &bytes[..bytes.len().min(64 * 1024)]).unwrap();
        let f = if *text || bytes.len() <= 64 * 1024 {
            file.clone()
        } else {
            small
        };
        bad.extend(run_file(&f, &|p, b| read(p, b), *text));
        mutants += MUTANTS_PER_FILE;
    }
    // Calibration: every file of every real calibration folder, in place in a copy.
    let mut calib_dirs = vec![data.join("calib/kitti360")];
    for rel in [
        "kitti-raw/2011_09_26",
        "semantickitti/sequences/00",
        "kitti-object/training/calib",
        "nuscenes",
    ] {
        match shared(rel) {
            Some(d) => calib_dirs.push(d),
            None => eprintln!("skipped: ../shared/data/{rel} not found"),
        }
    }
    for dir in calib_dirs {
        let tmp = tempfile::tempdir().unwrap();
        let names: Vec<PathBuf> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.is_file() && p.extension().is_some_and(|e| e == "txt" || e == "json"))
            .filter(|p| !p.ends_with("times.txt") && !p.ends_with("poses.txt"))
            .take(3)
            .collect();
        for n in &names {
            std::fs::copy(n, tmp.path().join(n.file_name().unwrap())).unwrap();
        }
        // A folder that holds a pair (KITTI raw, KITTI-360) or a calib.txt is loaded as a
        // folder; files of other folders one by one.
        let as_folder = calib::load(tmp.path()).is_ok();
        for n in &names {
            let file = tmp.path().join(n.file_name().unwrap());
            let original = std::fs::read(&file).unwrap();
            let target = if as_folder {
                tmp.path().to_path_buf()
            } else {
                file.clone()
            };
            bad.extend(run_file(&file, &|p, b| read_calib_in(&target, p, b), true));
            std::fs::write(&file, original).unwrap();
            mutants += MUTANTS_PER_FILE;
        }
    }
    // A ROS 2 bag (index, chunks, CDR messages), opened and read as a drive.
    let tmp = tempfile::tempdir().unwrap();
    let bag = small_bag(&data.join("seq/velodyne/000000.bin"), tmp.path());
    bad.extend(run_file(&bag, &read_bag, false));
    mutants += MUTANTS_PER_FILE;
    let opened = BAGS_OPENED.load(std::sync::atomic::Ordering::Relaxed);
    assert!(
        opened > 0 && opened < MUTANTS_PER_FILE,
        "{opened} of {MUTANTS_PER_FILE} mutated bags opened: the mutants test nothing"
    );
    std::panic::set_hook(hook);
    assert!(
        bad.is_empty(),
        "{} of {mutants} mutants failed: {:?}",
        bad.len(),
        &bad[..bad.len().min(10)]
    );
    assert!(mutants >= 2000, "only {mutants} mutants");
}
