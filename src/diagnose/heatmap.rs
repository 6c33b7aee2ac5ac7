//! The campaign's map: one row per operating point, one column per measure and per phase,
//! each cell coloured by its z-score (blue: the measurement below the twin, red: above;
//! full colour at |z| = 4) and printed with it; a cell that differs is framed.

use super::{Diagnosis, MEASURES};
use crate::plot::{err, fonts, FONT};
use anyhow::Result;
use plotters::prelude::*;
use std::path::Path;

/// The phase columns, in time order.
const PHASES: [&str; 3] = ["start-up", "steady", "tail"];

/// z at which a cell's colour is full.
const FULL: f64 = 4.0;

/// Diverging colour of a z: white at 0, blue below, red above.
fn colour(z: Option<f64>) -> RGBColor {
    let Some(z) = z.filter(|z| z.is_finite()) else {
        return RGBColor(225, 225, 225);
    };
    let s = (z.abs() / FULL).min(1.0);
    let fade = |c: u8| (255.0 - s * (255.0 - c as f64)).round() as u8;
    if z < 0.0 {
        RGBColor(fade(33), fade(102), fade(172))
    } else {
        RGBColor(fade(178), fade(24), fade(43))
    }
}

/// Writes the map as a PNG.
pub fn png(path: &Path, d: &Diagnosis) -> Result<()> {
    fonts()?;
    let columns: Vec<&str> = MEASURES.iter().copied().chain(PHASES).collect();
    let (cw, ch, left, top) = (104i32, 44i32, 170i32, 80i32);
    let w = (left + cw * columns.len() as i32 + 20) as u32;
    let h = (top + ch * d.runs.len().max(1) as i32 + 50) as u32;
    let root = BitMapBackend::new(path, (w, h)).into_drawing_area();
    root.fill(&WHITE).map_err(err(path))?;
    let text = |s: &str, x: i32, y: i32, size: i32| {
        root.draw(&Text::new(
            s.to_string(),
            (x, y),
            (FONT, size).into_font().color(&BLACK),
        ))
    };
    text("z-score: measured against the twin, per run", 14, 12, 20).map_err(err(path))?;
    text(
        "measures (left) and heap residual by phase (right); framed: differs",
        14,
        38,
        14,
    )
    .map_err(err(path))?;
    for (j, c) in columns.iter().enumerate() {
        let label = if j < MEASURES.len() {
            c.to_string()
        } else {
            format!("h {c}")
        };
        text(&label, left + cw * j as i32 + 8, top - 20, 14).map_err(err(path))?;
    }
    for (i, r) in d.runs.iter().enumerate() {
        let y = top + ch * i as i32;
        text(&r.id, 14, y + 14, 15).map_err(err(path))?;
        let cells: Vec<(Option<f64>, bool)> = r
            .measures
            .iter()
            .map(|c| (c.z, c.differs))
            .chain(PHASES.iter().map(|p| {
                let ph = r.phases.iter().find(|x| x.name == *p);
                (ph.map(|x| x.z), ph.is_some_and(|x| x.outside))
            }))
            .collect();
        for (j, (z, framed)) in cells.into_iter().enumerate() {
            let x = left + cw * j as i32;
            root.draw(&Rectangle::new(
                [(x + 2, y + 2), (x + cw - 2, y + ch - 2)],
                colour(z).filled(),
            ))
            .map_err(err(path))?;
            if framed {
                root.draw(&Rectangle::new(
                    [(x + 2, y + 2), (x + cw - 2, y + ch - 2)],
                    BLACK.stroke_width(3),
                ))
                .map_err(err(path))?;
            }
            let label = z.map_or("-".to_string(), |z| format!("{z:+.1}"));
            text(&label, x + cw / 2 - 16, y + 14, 15).map_err(err(path))?;
        }
    }
    root.present().map_err(err(path))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn colours_diverge_and_saturate() {
        assert_eq!(colour(Some(0.0)), RGBColor(255, 255, 255));
        assert_eq!(colour(Some(-9.0)), RGBColor(33, 102, 172));
        assert_eq!(colour(Some(4.0)), RGBColor(178, 24, 43));
        assert_eq!(colour(None), RGBColor(225, 225, 225));
        let half = colour(Some(2.0));
        assert!(half.0 > 178 && half.1 > 24 && half.0 < 255);
    }
}
