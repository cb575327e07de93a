//! Pictures of a run: the training curves (`curves.svg`, drawn with `plotters`: axes, ticks,
//! axis labels, legend) and prediction overlays (PNG, the `image` crate). Overlays are written
//! atomically (`path.tmp`, then rename); the curves are returned as text for the run folder's
//! atomic writer.

use image::RgbImage;
use plotters::prelude::*;
use std::path::Path;

/// Writes a PNG atomically.
pub fn save_png(img: &RgbImage, path: &Path) -> Result<(), image::ImageError> {
    let mut bytes = std::io::Cursor::new(Vec::new());
    img.write_to(&mut bytes, image::ImageFormat::Png)?;
    crate::atomic::write_atomic(path, bytes.get_ref()).map_err(image::ImageError::IoError)
}

/// Colour of the training-loss curve (blue).
pub const LOSS_COLOUR: RGBColor = RGBColor(40, 90, 220);
/// Colour of the per-image-mean validation IoU curve (green).
pub const IOU_COLOUR: RGBColor = RGBColor(30, 170, 60);

/// An error of drawing the curves (plotters' message).
#[derive(Debug, thiserror::Error)]
#[error("drawing the training curves: {0}")]
pub struct PlotError(String);

fn plot_err(e: impl std::fmt::Display) -> PlotError {
    PlotError(e.to_string())
}

/// The epochs (1-based) and finite values of a per-epoch series.
fn points(vals: &[f64]) -> Vec<(i32, f64)> {
    vals.iter()
        .enumerate()
        .filter(|(_, v)| v.is_finite())
        .map(|(i, &v)| (i as i32 + 1, v))
        .collect()
}

/// A 720x400 SVG of the training curves: training loss per epoch on the left axis (0 to its
/// maximum), validation IoU (per-image mean) per epoch on the right axis (0..1), epochs along
/// x, with ticks, axis labels and a legend. Non-finite values (no validation) are left out.
pub fn curves_svg(loss: &[f64], iou: &[f64]) -> Result<String, PlotError> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (720, 400)).into_drawing_area();
        root.fill(&WHITE).map_err(plot_err)?;
        let (loss_pts, iou_pts) = (points(loss), points(iou));
        let n = loss.len().max(iou.len()).max(2) as i32;
        let lmax = loss_pts.iter().map(|p| p.1).fold(0.0, f64::max).max(1e-6) * 1.05;
        let mut chart = ChartBuilder::on(&root)
            .caption("training curves", ("sans-serif", 18))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .right_y_label_area_size(60)
            .build_cartesian_2d(1..n, 0.0..lmax)
            .map_err(plot_err)?
            .set_secondary_coord(1..n, 0.0..1.0);
        chart
            .configure_mesh()
            .x_desc("epoch")
            .y_desc("training loss")
            .x_labels(n.min(10) as usize)
            .y_label_formatter(&|y| format!("{y:.3}"))
            .draw()
            .map_err(plot_err)?;
        chart
            .configure_secondary_axes()
            .y_desc("validation IoU (per-image mean)")
            .y_label_formatter(&|y| format!("{y:.1}"))
            .draw()
            .map_err(plot_err)?;
        chart
            .draw_series(LineSeries::new(
                loss_pts.clone(),
                LOSS_COLOUR.stroke_width(2),
            ))
            .map_err(plot_err)?
            .label("training loss (left)")
            .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], LOSS_COLOUR.stroke_width(2)));
        chart
            .draw_series(
                loss_pts
                    .iter()
                    .map(|&p| Circle::new(p, 3, LOSS_COLOUR.filled())),
            )
            .map_err(plot_err)?;
        chart
            .draw_secondary_series(LineSeries::new(iou_pts.clone(), IOU_COLOUR.stroke_width(2)))
            .map_err(plot_err)?
            .label("validation IoU (right)")
            .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], IOU_COLOUR.stroke_width(2)));
        chart
            .draw_secondary_series(
                iou_pts
                    .iter()
                    .map(|&p| Circle::new(p, 3, IOU_COLOUR.filled())),
            )
            .map_err(plot_err)?;
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::LowerRight)
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()
            .map_err(plot_err)?;
        root.present().map_err(plot_err)?;
    }
    Ok(svg)
}

/// An overlay of a prediction on `canvas`: with ground truth, true positives green, false
/// positives red, misses blue (void truth, NaN, left as the image); without, predicted road
/// green. Blended at 50%.
pub fn overlay(canvas: &RgbImage, prob: &[f32], gt: Option<&[f32]>, threshold: f32) -> RgbImage {
    let mut out = canvas.clone();
    for (i, px) in out.pixels_mut().enumerate() {
        let pred = prob[i] >= threshold;
        let truth = gt.map(|g| g[i]);
        if truth.is_some_and(|t| t.is_nan()) {
            continue; // void: not scored, left as the image
        }
        let colour = match truth.map(|t| t >= 0.5) {
            Some(true) if pred => Some([0u8, 200, 0]),
            Some(false) if pred => Some([220, 0, 0]),
            Some(true) => Some([0, 0, 230]),
            None if pred => Some([0, 200, 0]),
            _ => None,
        };
        if let Some(c) = colour {
            for (v, c) in px.0.iter_mut().zip(c) {
                *v = ((*v as u16 + c as u16) / 2) as u8;
            }
        }
    }
    out
}

#[cfg(test)]
mod curve_tests {
    use super::*;

    #[test]
    fn the_curves_have_axis_labels_ticks_and_a_legend() {
        let svg = curves_svg(&[0.8, 0.5, 0.4, 0.35], &[0.3, 0.6, f64::NAN, 0.8]).unwrap();
        assert!(svg.starts_with("<svg"), "{}", &svg[..svg.len().min(200)]);
        // The SVG's text elements: axis descriptions, tick labels, legend entries.
        let texts: Vec<&str> = svg
            .split("<text")
            .skip(1)
            .filter_map(|t| t.split_once('>'))
            .filter_map(|(_, rest)| rest.split_once("</text>"))
            .map(|(t, _)| t.trim())
            .collect();
        for want in [
            "epoch",
            "training loss",
            "validation IoU (per-image mean)",
            "training loss (left)",
            "validation IoU (right)",
            "0.5",
            "1.0",
            "1",
            "4",
        ] {
            assert!(
                texts.contains(&want),
                "no text `{want}` in the SVG: {texts:?}"
            );
        }
        // Both series are drawn in their colours (polylines and markers).
        assert!(svg.contains("#285ADC") && svg.contains("#1EAA3C"));
    }

    #[test]
    fn curves_of_one_epoch_and_of_no_validation_draw() {
        let svg = curves_svg(&[0.7], &[f64::NAN]).unwrap();
        assert!(svg.contains("epoch"));
        assert!(curves_svg(&[], &[]).is_ok());
    }
}
