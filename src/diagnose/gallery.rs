//! The signature gallery: one strip per candidate, its signature at the fitted strength
//! (bars, one per run and measure, in sigmas) against the residual that re-tuning left
//! (dots). A candidate that explains the residual has bars under the dots; one that
//! does not points elsewhere. The best is drawn first.

use super::campaign::Ranked;
use crate::plot::{err, fonts, FONT};
use anyhow::Result;
use plotters::prelude::*;
use std::path::Path;

/// Writes the gallery as a PNG.
pub fn png(path: &Path, r: &Ranked) -> Result<()> {
    fonts()?;
    let pb = &r.problem;
    let y = pb.y();
    let left_after_retune = super::ranking::fit_with(pb, &y, &r.plan.base, None)
        .map_or(y.clone(), |f| f.solution.residual);
    let strips: Vec<_> = r
        .ranking
        .ranking
        .iter()
        .filter_map(|c| {
            let (col, info) = r.plan.candidates.iter().find(|(_, i)| i.name == c.effect)?;
            let k = if c.strength == 0.0 {
                1.0
            } else {
                c.strength / info.probe
            };
            Some((
                c,
                pb.columns[*col].iter().map(|a| a * k).collect::<Vec<f64>>(),
            ))
        })
        .collect();
    let n = pb.rows.len().max(1);
    let (sw, sh) = (60 + 28 * n as u32, 170u32);
    let h = 40 + sh * strips.len().max(1) as u32;
    let root = BitMapBackend::new(path, (sw.max(640), h)).into_drawing_area();
    root.fill(&WHITE).map_err(err(path))?;
    root.draw(&Text::new(
        "signatures at the fitted strength (bars) against the residual after re-tuning (dots), in sigmas",
        (10, 10),
        (FONT, 16).into_font().color(&BLACK),
    ))
    .map_err(err(path))?;
    let (_, body) = root.split_vertically(36);
    let areas = body.split_evenly((strips.len().max(1), 1));
    let span = left_after_retune
        .iter()
        .chain(strips.iter().flat_map(|s| s.1.iter()))
        .fold(
            1.0f64,
            |m, v| if v.is_finite() { m.max(v.abs()) } else { m },
        )
        * 1.1;
    for ((c, sig), area) in strips.iter().zip(areas) {
        let mut chart = ChartBuilder::on(&area)
            .caption(
                format!(
                    "{}: {:.0} % explained, strength {:.4}",
                    c.effect,
                    100.0 * c.share_explained,
                    c.strength
                ),
                (FONT, 14),
            )
            .margin(6)
            .x_label_area_size(22)
            .y_label_area_size(40)
            .build_cartesian_2d(0f64..n as f64, -span..span)
            .map_err(err(path))?;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(n.min(16))
            .x_label_formatter(&|x| {
                let i = x.floor() as usize;
                pb.rows.get(i).map_or(String::new(), |r| {
                    format!("{}:{}", r.run + 1, short(r.measure))
                })
            })
            .label_style((FONT, 10))
            .draw()
            .map_err(err(path))?;
        chart
            .draw_series(sig.iter().enumerate().map(|(i, v)| {
                let x = i as f64;
                let colour = if c.significant {
                    RGBColor(33, 102, 172)
                } else {
                    RGBColor(150, 150, 150)
                };
                Rectangle::new([(x + 0.15, 0.0), (x + 0.85, *v)], colour.mix(0.7).filled())
            }))
            .map_err(err(path))?;
        chart
            .draw_series(
                left_after_retune.iter().enumerate().map(|(i, v)| {
                    Circle::new((i as f64 + 0.5, *v), 4, RGBColor(178, 24, 43).filled())
                }),
            )
            .map_err(err(path))?;
    }
    root.present().map_err(err(path))?;
    Ok(())
}

fn short(measure: &str) -> &str {
    match measure {
        "rc" => "Rc",
        "startup" => "t0",
        "t90" => "t90",
        _ => "hf",
    }
}
