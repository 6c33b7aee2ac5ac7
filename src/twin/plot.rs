//! The twin's pictures: a run's predicted band and measured heap height over time with
//! R_c marked (and the trough's reconstructed amplitude below), and a campaign's
//! measured and predicted R_c over the operating points.

use super::outcome::{gamma, RunTwin};
use super::wall_motion::Reconstruction;
use crate::plot::{err, fonts, FONT};
use anyhow::Result;
use plotters::prelude::*;
use std::path::Path;

const MEASURED: RGBColor = RGBColor(200, 30, 30);
const PREDICTED: RGBColor = RGBColor(30, 80, 200);

/// `twin.png` of one run.
pub fn run_png(path: &Path, twin: &RunTwin, recon: &Reconstruction) -> Result<()> {
    fonts()?;
    let b = &twin.band;
    let root = BitMapBackend::new(path, (1000, 760)).into_drawing_area();
    root.fill(&WHITE).map_err(err(path))?;
    let (top, bottom) = root.split_vertically(560);
    let t_max = b.t.last().copied().unwrap_or(1.0).max(1e-3);
    let h_max =
        b.hi.iter()
            .chain(&b.measured)
            .copied()
            .fold(0.0f64, f64::max)
            .max(1e-3)
            * 1.08;
    let c = &twin.comparison;
    let title = format!(
        "{}: A {:.3} mm, f {:.1} Hz, {} seeds, {}",
        twin.id, twin.drive_amplitude_mm, twin.drive_frequency_hz, c.seeds, c.verdict.verdict
    );
    let mut chart = ChartBuilder::on(&top)
        .caption(title, (FONT, 22))
        .margin(12)
        .x_label_area_size(36)
        .y_label_area_size(56)
        .build_cartesian_2d(0.0..t_max, 0.0..h_max)
        .map_err(err(path))?;
    chart
        .configure_mesh()
        .x_desc("time since drive on (s)")
        .y_desc("heap height (mm)")
        .label_style((FONT, 14))
        .draw()
        .map_err(err(path))?;
    let band: Vec<(f64, f64)> =
        b.t.iter()
            .zip(&b.hi)
            .map(|(t, h)| (*t, *h))
            .chain(b.t.iter().zip(&b.lo).rev().map(|(t, l)| (*t, l.max(0.0))))
            .collect();
    chart
        .draw_series(std::iter::once(Polygon::new(band, PREDICTED.mix(0.18))))
        .map_err(err(path))?
        .label("predicted band (new packing, ±2σ)")
        .legend(|(x, y)| {
            Rectangle::new([(x, y - 5), (x + 18, y + 5)], PREDICTED.mix(0.3).filled())
        });
    chart
        .draw_series(LineSeries::new(
            b.t.iter().zip(&b.mean).map(|(t, h)| (*t, *h)),
            PREDICTED.stroke_width(2),
        ))
        .map_err(err(path))?
        .label("predicted mean")
        .legend(|(x, y)| PathElement::new([(x, y), (x + 18, y)], PREDICTED.stroke_width(2)));
    chart
        .draw_series(LineSeries::new(
            b.t.iter().zip(&b.measured).map(|(t, h)| (*t, *h)),
            MEASURED.stroke_width(1),
        ))
        .map_err(err(path))?
        .label("measured")
        .legend(|(x, y)| PathElement::new([(x, y), (x + 18, y)], MEASURED.stroke_width(2)));
    // R_c: the measured curve's linear part, as a line over its window
    if let (Some(rc), Some((a, w_end))) = (c.measure("rc"), c.window_s) {
        if let (Some(m), Some(p)) = (rc.measured, rc.predicted) {
            let i = b.t.partition_point(|&s| s < a);
            let j = b.t.partition_point(|&s| s <= w_end);
            if let Some(fit) = crate::measures::fit::least_squares(&b.t[i..j], &b.measured[i..j]) {
                chart
                    .draw_series(LineSeries::new(
                        [(a, fit.at(a)), (w_end, fit.at(w_end))],
                        BLACK.stroke_width(2),
                    ))
                    .map_err(err(path))?
                    .label(format!(
                        "R_c measured {m:.4} /s, predicted {p:.4} ± {:.4} /s (z {})",
                        rc.sigma,
                        rc.z.map_or("-".into(), |z| format!("{z:.1}"))
                    ))
                    .legend(|(x, y)| {
                        PathElement::new([(x, y), (x + 18, y)], BLACK.stroke_width(2))
                    });
            }
        }
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .label_font((FONT, 14))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(err(path))?;

    // the trough's amplitude, as reconstructed (sensor response taken out) and as read
    let amp_max = recon
        .envelope
        .iter()
        .map(|e| e.1)
        .fold(twin.drive_amplitude_mm, f64::max)
        .max(1e-3)
        * 1.15;
    let mut lower = ChartBuilder::on(&bottom)
        .margin(12)
        .x_label_area_size(30)
        .y_label_area_size(56)
        .build_cartesian_2d(0.0..t_max, 0.0..amp_max)
        .map_err(err(path))?;
    lower
        .configure_mesh()
        .y_desc("amplitude (mm)")
        .label_style((FONT, 13))
        .draw()
        .map_err(err(path))?;
    lower
        .draw_series(LineSeries::new(
            recon.envelope.iter().copied(),
            BLACK.stroke_width(2),
        ))
        .map_err(err(path))?
        .label(format!(
            "trough amplitude, reconstructed ({:.4} mm at {:.3} Hz; read {:.4} mm)",
            recon.amplitude_mm, recon.frequency_hz, recon.read_amplitude_mm
        ))
        .legend(|(x, y)| PathElement::new([(x, y), (x + 18, y)], BLACK.stroke_width(2)));
    lower
        .draw_series(LineSeries::new(
            [
                (0.0, twin.drive_amplitude_mm),
                (t_max, twin.drive_amplitude_mm),
            ],
            RGBColor(120, 120, 120).stroke_width(1),
        ))
        .map_err(err(path))?
        .label("commanded")
        .legend(|(x, y)| PathElement::new([(x, y), (x + 18, y)], RGBColor(120, 120, 120)));
    lower
        .configure_series_labels()
        .position(SeriesLabelPosition::LowerRight)
        .label_font((FONT, 13))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(err(path))?;
    root.present().map_err(err(path))?;
    Ok(())
}

/// `campaign.png`: R_c measured and predicted (±2σ) against the drive's Γ.
pub fn campaign_png(path: &Path, runs: &[RunTwin]) -> Result<()> {
    fonts()?;
    // (Γ, measured R_c, predicted R_c and its 2σ, run id)
    type Point<'a> = (f64, Option<f64>, Option<(f64, f64)>, &'a str);
    let pts: Vec<Point> = runs
        .iter()
        .map(|r| {
            let g = gamma(r.drive_amplitude_mm, r.drive_frequency_hz);
            let rc = r.comparison.measure("rc");
            (
                g,
                rc.and_then(|m| m.measured),
                rc.and_then(|m| m.predicted.map(|p| (p, 2.0 * m.sigma))),
                r.id.as_str(),
            )
        })
        .collect();
    let g_lo = pts.iter().map(|p| p.0).fold(f64::INFINITY, f64::min);
    let g_hi = pts.iter().map(|p| p.0).fold(f64::NEG_INFINITY, f64::max);
    let pad = ((g_hi - g_lo) * 0.15).max(0.2);
    let y_hi = pts
        .iter()
        .flat_map(|p| [p.1.unwrap_or(0.0), p.2.map_or(0.0, |(v, e)| v + e)])
        .fold(0.0f64, f64::max)
        .max(1e-3)
        * 1.15;
    let root = BitMapBackend::new(path, (900, 600)).into_drawing_area();
    root.fill(&WHITE).map_err(err(path))?;
    let mut chart = ChartBuilder::on(&root)
        .caption("R_c over the operating points", (FONT, 22))
        .margin(14)
        .x_label_area_size(40)
        .y_label_area_size(64)
        .build_cartesian_2d((g_lo - pad)..(g_hi + pad), 0.0..y_hi)
        .map_err(err(path))?;
    chart
        .configure_mesh()
        .x_desc("Γ = A (2πf)² / g")
        .y_desc("R_c (1/s)")
        .label_style((FONT, 14))
        .draw()
        .map_err(err(path))?;
    chart
        .draw_series(pts.iter().filter_map(|p| {
            p.2.map(|(v, e)| {
                ErrorBar::new_vertical(p.0 + 0.01 * pad, v - e, v, v + e, PREDICTED.filled(), 8)
            })
        }))
        .map_err(err(path))?
        .label("predicted (±2σ)")
        .legend(|(x, y)| Circle::new((x + 9, y), 4, PREDICTED.filled()));
    chart
        .draw_series(pts.iter().filter_map(|p| {
            p.1.map(|m| Circle::new((p.0 - 0.01 * pad, m), 5, MEASURED.filled()))
        }))
        .map_err(err(path))?
        .label("measured")
        .legend(|(x, y)| Circle::new((x + 9, y), 5, MEASURED.filled()));
    chart
        .draw_series(pts.iter().map(|p| {
            Text::new(
                p.3.to_string(),
                (p.0, y_hi * 0.04),
                (FONT, 12).into_font().color(&BLACK),
            )
        }))
        .map_err(err(path))?;
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .label_font((FONT, 14))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(err(path))?;
    root.present().map_err(err(path))?;
    Ok(())
}
