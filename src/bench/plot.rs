//! PNG plots of a run record (`vibrotwin bench plot`): the displacement over a few
//! periods of the hold, the amplitude envelope over the run against the setpoint, and
//! the heap height against what the fill can make. Drawn with plotters' bitmap backend;
//! text uses DejaVu Sans compiled into the binary (plotters' `ab_glyph`), so no system
//! font or fontconfig is needed.

use std::path::{Path, PathBuf};
use std::sync::Once;

use plotters::prelude::*;

use crate::record::run_toml::fill_height_mm;
use crate::record::RunRecord;

const SIZE: (u32, u32) = (1000, 560);
/// Periods shown in the zoom.
const ZOOM_PERIODS: f64 = 5.0;
/// Periods per point of the amplitude envelope.
const ENVELOPE_PERIODS: f64 = 4.0;

#[derive(Debug, thiserror::Error)]
#[error("{path}: {message}")]
pub struct PlotError {
    pub path: PathBuf,
    pub message: String,
}

fn err(path: &Path) -> impl Fn(String) -> PlotError + '_ {
    move |message| PlotError {
        path: path.to_path_buf(),
        message,
    }
}

/// Makes the embedded font plotters' `sans-serif`.
pub fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        if plotters::style::register_font("sans-serif", FontStyle::Normal, dejavu::sans::regular())
            .is_err()
        {
            tracing::warn!("the embedded font did not load: plots will have no text");
        }
    });
}

/// Writes the run's plots into `out`; returns the files written.
pub fn plot_run(r: &RunRecord, out: &Path) -> Result<Vec<PathBuf>, PlotError> {
    register_font();
    std::fs::create_dir_all(out).map_err(|e| err(out)(e.to_string()))?;
    let mut files = Vec::new();
    let id = &r.run.run.id;
    let f = r.run.drive.frequency_hz;
    if !r.displacement.is_empty() {
        let p = out.join("displacement_zoom.png");
        let (from, to) = zoom_window(r, f);
        let xs: Vec<(f64, f64)> = r
            .displacement
            .iter()
            .copied()
            .filter(|(t, _)| (from..=to).contains(t))
            .collect();
        line_plot(
            &p,
            &format!("{id}: displacement, {ZOOM_PERIODS} periods of the hold"),
            "t (s)",
            "x (mm, as read)",
            &[("x", &xs, BLUE)],
            &[],
        )?;
        files.push(p);
        let p = out.join("amplitude_envelope.png");
        let env = envelope(&r.displacement, f);
        let response = r.run.sensor.as_ref().map(|s| s.amplitude_response(f));
        let corrected: Vec<(f64, f64)> = match response {
            Some(g) => env.iter().map(|&(t, a)| (t, a / g)).collect(),
            None => Vec::new(),
        };
        let mut series = vec![("measured (half peak-to-peak)", &env, BLUE)];
        if !corrected.is_empty() {
            series.push(("corrected for the laser's response", &corrected, RED));
        }
        line_plot(
            &p,
            &format!("{id}: amplitude envelope"),
            "t (s)",
            "amplitude (mm)",
            &series,
            &[("set", r.run.drive.amplitude_mm)],
        )?;
        files.push(p);
    }
    if !r.heap.is_empty() {
        let p = out.join("heap.png");
        let cap = fill_height_mm(&r.run.fill, &r.run.silo);
        line_plot(
            &p,
            &format!("{id}: heap height"),
            "t (s)",
            "h (mm)",
            &[("heap", &r.heap, BLUE)],
            &[("what the fill can make", cap)],
        )?;
        files.push(p);
    }
    Ok(files)
}

/// A few periods from the middle of the hold (or of the record).
fn zoom_window(r: &RunRecord, f: f64) -> (f64, f64) {
    let t = |kind: &str| r.events.iter().find(|e| e.kind == kind).map(|e| e.t_s);
    let first = r.displacement.first().map_or(0.0, |s| s.0);
    let last = r.displacement.last().map_or(0.0, |s| s.0);
    let (a, b) = match (t("ramp_up_done"), t("ramp_down")) {
        (Some(a), Some(b)) if b > a => (a, b),
        _ => (first, last),
    };
    let mid = 0.5 * (a + b);
    let half = 0.5 * ZOOM_PERIODS / f;
    (mid - half, mid + half)
}

/// Half the peak-to-peak displacement over consecutive windows of a few periods.
pub fn envelope(xs: &[(f64, f64)], f: f64) -> Vec<(f64, f64)> {
    let w = ENVELOPE_PERIODS / f;
    let mut out = Vec::new();
    let mut i = 0;
    while i < xs.len() {
        let t0 = xs[i].0;
        let (mut lo, mut hi, mut j) = (f64::MAX, f64::MIN, i);
        while j < xs.len() && xs[j].0 < t0 + w {
            lo = lo.min(xs[j].1);
            hi = hi.max(xs[j].1);
            j += 1;
        }
        if j > i + 1 {
            out.push((0.5 * (t0 + xs[j - 1].0), 0.5 * (hi - lo)));
        }
        i = j.max(i + 1);
    }
    out
}

type Series<'a> = (&'a str, &'a Vec<(f64, f64)>, RGBColor);

fn line_plot(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series<'_>],
    levels: &[(&str, f64)],
) -> Result<(), PlotError> {
    let e = err(path);
    let all = series.iter().flat_map(|s| s.1.iter());
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for &(x, y) in all {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    for &(_, v) in levels {
        y0 = y0.min(v);
        y1 = y1.max(v);
    }
    if x0 > x1 {
        (x0, x1, y0, y1) = (0.0, 1.0, 0.0, 1.0);
    }
    let pad = 0.05 * (y1 - y0).max(1e-6);
    let (y0, y1) = (y0 - pad, y1 + pad);
    let x1 = if x1 > x0 { x1 } else { x0 + 1e-6 };
    let root = BitMapBackend::new(path, SIZE).into_drawing_area();
    root.fill(&WHITE).map_err(|x| e(x.to_string()))?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(70)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(|x| e(x.to_string()))?;
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc(y_label)
        .label_style(("sans-serif", 14))
        .draw()
        .map_err(|x| e(x.to_string()))?;
    for &(name, data, color) in series {
        chart
            .draw_series(LineSeries::new(data.iter().copied(), color.stroke_width(1)))
            .map_err(|x| e(x.to_string()))?
            .label(name)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], color));
    }
    for &(name, v) in levels {
        chart
            .draw_series(LineSeries::new([(x0, v), (x1, v)], BLACK.stroke_width(1)))
            .map_err(|x| e(x.to_string()))?
            .label(format!("{name} {v:.3} mm"))
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], BLACK));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .draw()
        .map_err(|x| e(x.to_string()))?;
    root.present().map_err(|x| e(x.to_string()))?;
    Ok(())
}

/// How many pixels of a `w`×`h` RGB buffer `text` darkens, drawn with the embedded font:
/// a check that text renders on a machine with no fonts installed.
pub fn text_ink(text: &str, w: u32, h: u32) -> usize {
    register_font();
    let mut buf = vec![255u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        let _ = root.draw_text(text, &("sans-serif", 20).into_font().color(&BLACK), (2, 2));
        let _ = root.present();
    }
    buf.chunks(3).filter(|p| p.iter().any(|&c| c < 128)).count()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_renders_with_the_embedded_font() {
        assert_eq!(text_ink("", 200, 40), 0);
        let ink = text_ink("heap 12.5 mm", 200, 40);
        assert!(ink > 50, "{ink} dark pixels");
    }

    #[test]
    fn the_envelope_follows_a_ramped_sine() {
        let xs: Vec<(f64, f64)> = (0..5000)
            .map(|i| {
                let t = f64::from(i) / 5000.0;
                (t, 0.3 * t * (2.0 * std::f64::consts::PI * 50.0 * t).sin())
            })
            .collect();
        let env = envelope(&xs, 50.0);
        assert!(env.len() >= 12, "{}", env.len());
        let last = env.last().expect("points");
        assert!((last.1 - 0.3 * last.0).abs() < 0.02, "{last:?}");
    }
}
