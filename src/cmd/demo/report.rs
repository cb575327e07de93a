//! The demo's results: evaluation of each model on the validation drive's dense masks, the
//! trivial baselines, the paper-style table (Markdown and JSON) and the pictures (training
//! curves, montage, mixing sweep), drawn with the `image` crate.

use anyhow::{Context, Result};
use image::{GrayImage, Rgb, RgbImage};
use serde::Serialize;
use std::path::Path;
use trainer::data::Dataset;
use trainer::eval::{Evaluation, Model};
use trainer::metrics::{self, Counts, Scores};
use trainer::train::EpochMetrics;

/// One trained model's row of the table.
#[derive(Debug, Clone, Serialize)]
pub struct ModelRow {
    /// Short key (`2d`, `proj`, `mix`, `mix-0.25`, ...).
    pub key: String,
    /// What it was trained on, in words.
    pub label: String,
    /// Fraction of the dense copies of the training frames in use (sweep axis; `None` for 2D-only).
    pub fraction_2d: Option<f64>,
    /// Training samples per epoch.
    pub samples: usize,
    /// Epochs run.
    pub epochs: usize,
    /// Optimizer steps run.
    pub steps: usize,
    /// Scores of the last checkpoint on the validation drive (threshold 0.5; void pixels of the
    /// dense masks, the parking bays, not scored).
    pub scores: Scores,
    /// The same with the void pixels scored as not road (`None` when no pixel is void).
    pub scores_void_as_not_road: Option<Scores>,
    /// Per-epoch validation IoU (per-image mean) during training.
    pub curve_iou: Vec<f64>,
    /// Per-epoch mean training loss.
    pub curve_loss: Vec<f64>,
    /// Per-frame pixel counts on the validation drive.
    pub frames: Vec<(String, Counts)>,
    /// Every training run of this model (one per training seed); `scores` and
    /// `scores_void_as_not_road` are their means, the curves and the frames those of the
    /// first.
    pub runs: Vec<RunScores>,
}

/// One training run's scores.
#[derive(Debug, Clone, Serialize)]
pub struct RunScores {
    /// Training seed.
    pub seed: u64,
    /// Scores on the validation drive.
    pub scores: Scores,
    /// The same with void pixels scored as not road.
    pub scores_void_as_not_road: Option<Scores>,
}

/// The mean of several runs' scores: per-image IoU, pooled IoU, precision and recall averaged;
/// counts summed over the runs; `images` of the first.
pub fn mean_scores(all: &[Scores]) -> Option<Scores> {
    let first = all.first()?;
    let n = all.len() as f64;
    let mean = |f: fn(&Scores) -> f64| all.iter().map(f).sum::<f64>() / n;
    let mut counts = Counts::default();
    for s in all {
        counts.add(&s.counts);
    }
    Some(Scores {
        iou_mean: mean(|s| s.iou_mean),
        iou_pooled: mean(|s| s.iou_pooled),
        precision: mean(|s| s.precision),
        recall: mean(|s| s.recall),
        images: first.images,
        counts,
    })
}

/// Sample standard deviation of the runs' per-image IoU (0 for one run).
pub fn sd_iou(runs: &[RunScores]) -> f64 {
    let n = runs.len();
    if n < 2 {
        return 0.0;
    }
    let m = runs.iter().map(|r| r.scores.iou_mean).sum::<f64>() / n as f64;
    (runs
        .iter()
        .map(|r| (r.scores.iou_mean - m).powi(2))
        .sum::<f64>()
        / (n - 1) as f64)
        .sqrt()
}

impl ModelRow {
    /// A row from the first run's metrics and evaluation and every run's scores (`runs`, the
    /// first included, which the row's scores average; empty: the first run's scores).
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        key: &str,
        label: &str,
        fraction_2d: Option<f64>,
        samples: usize,
        batch: usize,
        metrics: &[EpochMetrics],
        ev: Evaluation,
        runs: Vec<RunScores>,
    ) -> Self {
        let s: Vec<Scores> = runs.iter().map(|r| r.scores).collect();
        let v: Option<Vec<Scores>> = runs.iter().map(|r| r.scores_void_as_not_road).collect();
        let (scores, void) = match mean_scores(&s) {
            Some(m) => (m, v.and_then(|v| mean_scores(&v))),
            None => (ev.scores, ev.scores_void_as_not_road),
        };
        Self {
            key: key.into(),
            label: label.into(),
            fraction_2d,
            samples,
            epochs: metrics.len(),
            steps: metrics.len() * samples.div_ceil(batch),
            scores,
            scores_void_as_not_road: void,
            curve_iou: metrics
                .iter()
                .map(|m| m.val.map(|v| v.iou_mean).unwrap_or(f64::NAN))
                .collect(),
            curve_loss: metrics.iter().map(|m| m.train_loss).collect(),
            frames: ev.frames,
            runs,
        }
    }
}

/// Scores the run's last checkpoint on every frame of `val` with a dense mask.
pub fn evaluate_run(run: &Path, val: &Dataset) -> Result<(Model, Evaluation)> {
    let device = trainer::eval::parse_device("cpu")?;
    let ckpt = run.join("last.safetensors");
    let model = Model::load(&ckpt, &device)?;
    let ev = trainer::eval::evaluate_dataset(&model, val, 0.5)
        .with_context(|| format!("evaluating {}", ckpt.display()))?;
    Ok((model, ev))
}

fn read_mask(path: &Path, size: (u32, u32)) -> Result<Vec<f32>> {
    Ok(trainer::eval::read_gt(path, size)?)
}

fn image_size(path: &Path) -> Result<(u32, u32)> {
    image::image_dimensions(path).with_context(|| format!("reading {}", path.display()))
}

/// Trivial baselines on the validation drive: `all-road` (every pixel road) and `prior` (a
/// pixel is road when at least half of the training frames' dense masks have road there).
pub fn baselines(val: &Dataset, train_dense: &Dataset) -> Result<Vec<(String, Scores)>> {
    let frames: Vec<_> = val.frames.iter().filter(|f| f.gt.is_some()).collect();
    let Some(first) = frames.first() else {
        anyhow::bail!("{}: no frame with gt/", val.root.display());
    };
    let size = image_size(&first.image)?;
    let n = (size.0 * size.1) as usize;
    let mut freq = vec![0f32; n];
    let mut k = 0f32;
    for f in &train_dense.frames {
        let Some(g) = &f.gt else { continue };
        if image_size(&f.image)? != size {
            continue;
        }
        // Void pixels count as not road in the prior.
        for (a, b) in freq.iter_mut().zip(read_mask(g, size)?) {
            *a += if b.is_nan() { 0.0 } else { b };
        }
        k += 1.0;
    }
    let prior: Vec<f32> = freq.iter().map(|v| v / k.max(1.0)).collect();
    let (mut all, mut pri) = (Vec::new(), Vec::new());
    for f in frames {
        let s = image_size(&f.image)?;
        let gt = read_mask(f.gt.as_ref().expect("filtered on gt"), s)?;
        let valid: Vec<bool> = gt.iter().map(|g| !g.is_nan()).collect();
        all.push(Counts::of(&vec![1.0; gt.len()], &gt, &valid, 0.5));
        if s == size {
            pri.push(Counts::of(&prior, &gt, &valid, 0.5));
        }
    }
    Ok(vec![
        ("all-road".into(), metrics::scores(&all)),
        ("prior".into(), metrics::scores(&pri)),
    ])
}

/// Colours of the models in the pictures: 2D only blue, projected only orange, mix green.
pub const COLOURS: [Rgb<u8>; 3] = [Rgb([40, 90, 220]), Rgb([230, 120, 20]), Rgb([30, 160, 60])];

fn line(img: &mut RgbImage, (x0, y0): (f64, f64), (x1, y1): (f64, f64), c: Rgb<u8>, thick: i64) {
    let n = ((x1 - x0).abs().max((y1 - y0).abs()).ceil() as usize).max(1);
    for i in 0..=n {
        let t = i as f64 / n as f64;
        let (x, y) = (x0 + t * (x1 - x0), y0 + t * (y1 - y0));
        for dx in 0..thick {
            for dy in 0..thick {
                let (px, py) = (x.round() as i64 + dx, y.round() as i64 + dy);
                if px >= 0 && py >= 0 && (px as u32) < img.width() && (py as u32) < img.height() {
                    img.put_pixel(px as u32, py as u32, c);
                }
            }
        }
    }
}

/// A plot panel at (`x`, `y`) of `w x h` pixels with a grid of tenths of `lo..hi`; returns
/// the mapping from (0..1 along x, value) to pixels.
fn panel(
    img: &mut RgbImage,
    (x, y, w, h): (f64, f64, f64, f64),
    (lo, hi): (f64, f64),
) -> impl Fn(f64, f64) -> (f64, f64) {
    for k in 0..=10 {
        let yy = y + h * k as f64 / 10.0;
        line(img, (x, yy), (x + w, yy), Rgb([225, 225, 225]), 1);
        let xx = x + w * k as f64 / 10.0;
        line(img, (xx, y), (xx, y + h), Rgb([240, 240, 240]), 1);
    }
    line(img, (x, y), (x, y + h), Rgb([0, 0, 0]), 1);
    line(img, (x, y + h), (x + w, y + h), Rgb([0, 0, 0]), 1);
    move |t: f64, v: f64| {
        let f = ((v - lo) / (hi - lo).max(1e-12)).clamp(0.0, 1.0);
        (x + w * t.clamp(0.0, 1.0), y + h * (1.0 - f))
    }
}

fn polyline(img: &mut RgbImage, pts: &[(f64, f64)], c: Rgb<u8>) {
    for p in pts.windows(2) {
        line(img, p[0], p[1], c, 2);
    }
    for &(x, y) in pts {
        line(img, (x - 3.0, y - 1.0), (x + 3.0, y - 1.0), c, 3);
    }
}

/// `curves.png`: top panel the validation IoU (per-image mean, axis 0..1) per epoch of each
/// model, bottom panel its training loss (axis 0..the largest loss); x is the share of the
/// common step budget done, so the three models line up although their epochs differ.
pub fn curves_png(rows: &[&ModelRow], path: &Path) -> Result<()> {
    let (w, h) = (720u32, 520u32);
    let mut img = RgbImage::from_pixel(w, h, Rgb([255, 255, 255]));
    let top = panel(&mut img, (30.0, 20.0, 670.0, 300.0), (0.0, 1.0));
    let lmax = rows
        .iter()
        .flat_map(|r| r.curve_loss.iter().copied())
        .filter(|v| v.is_finite())
        .fold(1e-12, f64::max);
    let bottom = panel(&mut img, (30.0, 350.0, 670.0, 150.0), (0.0, lmax));
    for (r, c) in rows.iter().zip(COLOURS) {
        let n = r.curve_iou.len().max(1) as f64;
        let iou: Vec<_> = (r.curve_iou.iter().enumerate())
            .filter(|(_, v)| v.is_finite())
            .map(|(i, &v)| top((i + 1) as f64 / n, v))
            .collect();
        polyline(&mut img, &iou, c);
        let loss: Vec<_> = (r.curve_loss.iter().enumerate())
            .map(|(i, &v)| bottom((i + 1) as f64 / n, v))
            .collect();
        polyline(&mut img, &loss, c);
    }
    save(&img, path)
}

/// `sweep.png`: validation IoU (per-image mean, green; pooled, dark green) against the share
/// of dense 2D frames added on top of all projected frames (x 0..1), with the 2D-only
/// model's IoU as a blue horizontal line; the y axis spans the values with a margin (grid of
/// tenths of that span; the numbers are in results.md).
pub fn sweep_png(sweep: &[&ModelRow], dense: &ModelRow, path: &Path) -> Result<(f64, f64)> {
    let vals: Vec<f64> = sweep
        .iter()
        .flat_map(|r| [r.scores.iou_mean, r.scores.iou_pooled])
        .chain([dense.scores.iou_mean, dense.scores.iou_pooled])
        .collect();
    let lo = vals.iter().copied().fold(1.0, f64::min);
    let hi = vals.iter().copied().fold(0.0, f64::max);
    let pad = ((hi - lo) * 0.15).max(0.01);
    let (lo, hi) = ((lo - pad).max(0.0), (hi + pad).min(1.0));
    let mut img = RgbImage::from_pixel(640, 400, Rgb([255, 255, 255]));
    let at = panel(&mut img, (30.0, 20.0, 580.0, 350.0), (lo, hi));
    for (v, c) in [
        (dense.scores.iou_mean, COLOURS[0]),
        (dense.scores.iou_pooled, Rgb([20, 40, 120])),
    ] {
        let (a, b) = (at(0.0, v), at(1.0, v));
        line(&mut img, a, b, c, 1);
    }
    let mean: Vec<_> = sweep
        .iter()
        .map(|r| at(r.fraction_2d.unwrap_or(0.0), r.scores.iou_mean))
        .collect();
    polyline(&mut img, &mean, COLOURS[2]);
    let pooled: Vec<_> = sweep
        .iter()
        .map(|r| at(r.fraction_2d.unwrap_or(0.0), r.scores.iou_pooled))
        .collect();
    polyline(&mut img, &pooled, Rgb([10, 90, 30]));
    save(&img, path)?;
    Ok((lo, hi))
}

fn save(img: &RgbImage, path: &Path) -> Result<()> {
    trainer::plot::save_png(img, path).with_context(|| format!("writing {}", path.display()))
}

fn gray_to_rgb(g: &[f32], w: u32, h: u32) -> RgbImage {
    RgbImage::from_fn(w, h, |x, y| {
        let g = g[(y * w + x) as usize];
        // Void (NaN) grey.
        let v = if g.is_nan() {
            128
        } else {
            (g.clamp(0.0, 1.0) * 255.0) as u8
        };
        Rgb([v, v, v])
    })
}

/// The projected lidar points of a frame on its image: road points green, other points red.
fn points_tile(img: &RgbImage, road: Option<&GrayImage>, points: Option<&GrayImage>) -> RgbImage {
    let mut out = RgbImage::from_fn(img.width(), img.height(), |x, y| {
        let p = img.get_pixel(x, y).0;
        Rgb([p[0] / 2, p[1] / 2, p[2] / 2])
    });
    for (x, y, px) in out.enumerate_pixels_mut() {
        let on = |m: Option<&GrayImage>| {
            m.is_some_and(|m| x < m.width() && y < m.height() && m.get_pixel(x, y).0[0] >= 128)
        };
        if on(road) {
            *px = Rgb([0, 230, 0]);
        } else if on(points) {
            *px = Rgb([230, 30, 30]);
        }
    }
    out
}

/// `montage.png`: one row per validation frame: image | dense 2D ground truth | projected
/// auto-labelled points (road green, other red) | each model's prediction (true positives
/// green, false positives red, misses blue), separated by 4-pixel white gaps.
pub fn montage_png(val: &Dataset, frames: &[usize], models: &[&Model], path: &Path) -> Result<()> {
    let mut tiles: Vec<Vec<RgbImage>> = Vec::new();
    for &i in frames {
        let f = &val.frames[i];
        let img = image::open(&f.image)
            .with_context(|| format!("reading {}", f.image.display()))?
            .to_rgb8();
        let (w, h) = img.dimensions();
        let gt = match &f.gt {
            Some(g) => read_mask(g, (w, h))?,
            None => vec![0.0; (w * h) as usize],
        };
        let open_gray = |p: &Option<std::path::PathBuf>| -> Result<Option<GrayImage>> {
            p.as_ref()
                .map(|p| {
                    image::open(p)
                        .map(|i| i.to_luma8())
                        .with_context(|| format!("reading {}", p.display()))
                })
                .transpose()
        };
        let (road, points) = (open_gray(&f.road)?, open_gray(&f.points)?);
        let mut row = vec![
            img.clone(),
            gray_to_rgb(&gt, w, h),
            points_tile(&img, road.as_ref(), points.as_ref()),
        ];
        for m in models {
            let prob = m
                .predict(&img)
                .with_context(|| format!("predicting {}", f.image.display()))?;
            row.push(trainer::plot::overlay(&img, &prob, Some(&gt), 0.5));
        }
        tiles.push(row);
    }
    let gap = 4u32;
    let tw = tiles.iter().flatten().map(|t| t.width()).max().unwrap_or(1);
    let th = tiles
        .iter()
        .flatten()
        .map(|t| t.height())
        .max()
        .unwrap_or(1);
    let cols = tiles.first().map(|r| r.len()).unwrap_or(1) as u32;
    let mut out = RgbImage::from_pixel(
        cols * (tw + gap) + gap,
        tiles.len() as u32 * (th + gap) + gap,
        Rgb([255, 255, 255]),
    );
    for (r, row) in tiles.iter().enumerate() {
        for (c, t) in row.iter().enumerate() {
            image::imageops::replace(
                &mut out,
                t,
                (gap + c as u32 * (tw + gap)) as i64,
                (gap + r as u32 * (th + gap)) as i64,
            );
        }
    }
    save(&out, path)
}

/// The paper-style Markdown table of `rows` (IoU in percent).
pub fn table_md(rows: &[&ModelRow]) -> String {
    let mut s = String::from(
        "| Training labels | Samples/epoch | Steps | IoU per image (%) | IoU pooled (%) | Precision (%) | Recall (%) | IoU per image, void as not road (%) |\n\
         |---|---:|---:|---:|---:|---:|---:|---:|\n",
    );
    for r in rows {
        let iou = if r.runs.len() > 1 {
            format!(
                "{:.2} ± {:.2} ({} seeds)",
                100.0 * r.scores.iou_mean,
                100.0 * sd_iou(&r.runs),
                r.runs.len()
            )
        } else {
            format!("{:.2}", 100.0 * r.scores.iou_mean)
        };
        s += &format!(
            "| {} | {} | {} | {} | {:.2} | {:.2} | {:.2} | {} |\n",
            r.label,
            r.samples,
            r.steps,
            iou,
            100.0 * r.scores.iou_pooled,
            100.0 * r.scores.precision,
            100.0 * r.scores.recall,
            r.scores_void_as_not_road
                .as_ref()
                .map_or("-".to_string(), |v| format!("{:.2}", 100.0 * v.iou_mean))
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scores(iou: f64, pooled: f64, tp: u64) -> Scores {
        Scores {
            iou_mean: iou,
            iou_pooled: pooled,
            precision: 0.9,
            recall: 0.8,
            images: 4,
            counts: Counts {
                tp,
                fp: 1,
                fn_: 2,
                tn: 3,
            },
        }
    }

    #[test]
    fn mean_and_sd_over_runs_by_hand() {
        let a = scores(0.90, 0.80, 10);
        let b = scores(0.92, 0.86, 20);
        let m = mean_scores(&[a, b]).expect("two runs");
        assert!((m.iou_mean - 0.91).abs() < 1e-12);
        assert!((m.iou_pooled - 0.83).abs() < 1e-12);
        assert_eq!((m.counts.tp, m.counts.fp, m.images), (30, 2, 4));
        assert!(mean_scores(&[]).is_none());
        let runs = |v: &[Scores]| -> Vec<RunScores> {
            v.iter()
                .enumerate()
                .map(|(i, s)| RunScores {
                    seed: i as u64,
                    scores: *s,
                    scores_void_as_not_road: None,
                })
                .collect()
        };
        // Sample sd of (0.90, 0.92): |0.02| / sqrt(2).
        assert!((sd_iou(&runs(&[a, b])) - 0.02 / 2f64.sqrt()).abs() < 1e-12);
        assert_eq!(sd_iou(&runs(&[a])), 0.0);
    }
}
