//! The diagnosis as people read it: `diagnosis.md` with its PNGs beside it,
//! `diagnosis.html` with the same pictures embedded (one file to mail), and the JSON
//! (`diagnosis.json`, or `--json FILE`) for scripts. Each file is written whole.

use super::campaign::Ranked;
use super::Diagnosis;
use crate::twin::replay::RunTwin;
use crate::twin::report::write_whole;
use anyhow::{Context, Result};
use base64::Engine as _;
use std::fmt::Write as _;
use std::path::Path;

fn opt(v: Option<f64>, digits: usize) -> String {
    v.map_or("-".into(), |v| format!("{v:+.digits$}"))
}

/// The Markdown body; `img` turns a picture's path (relative to the report) into what
/// the page shows.
fn markdown(
    d: &Diagnosis,
    twins: &[RunTwin],
    img: &dyn Fn(&str) -> Result<String>,
) -> Result<String> {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# Diagnosis\n\n**Verdict: {}.** {}\n",
        d.verdict, d.summary
    );
    let _ = writeln!(s, "{}\n", img("heatmap.png")?);
    let _ = writeln!(s, "## Per run and measure (z-scores)\n");
    let _ = writeln!(
        s,
        "| run | Γ | R_c | start-up | t90 | final height | RMSE | start-up phase | steady phase | tail phase |"
    );
    let _ = writeln!(s, "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
    for r in &d.runs {
        let _ = write!(s, "| {} | {:.2} ", r.id, r.gamma);
        for c in &r.measures {
            let mark = if c.differs { " **differs**" } else { "" };
            let _ = write!(s, "| {}{mark} ", opt(c.z, 1));
        }
        for p in ["start-up", "steady", "tail"] {
            let ph = r.phases.iter().find(|x| x.name == p);
            let cell = ph.map_or("-".into(), |x| {
                format!(
                    "{:+.2} mm (z {:+.1}){}",
                    x.bias_mm,
                    x.z,
                    if x.outside { " **outside**" } else { "" }
                )
            });
            let _ = write!(s, "| {cell} ");
        }
        let _ = writeln!(s, "|");
    }
    let _ = writeln!(s, "\n## Over the campaign\n");
    let _ = writeln!(
        s,
        "| measure | runs | combined z | p | differs | relative error per unit Γ |"
    );
    let _ = writeln!(s, "|---|---:|---:|---:|---|---:|");
    for c in &d.campaign {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} |",
            c.measure,
            c.runs,
            opt(c.combined_z, 2),
            c.p.map_or("-".into(), |p| format!("{p:.2e}")),
            if c.differs { "**yes**" } else { "no" },
            opt(c.error_slope_per_gamma, 3)
        );
    }
    let _ = writeln!(
        s,
        "\nCombined z = Σz / √n over the runs, held against Student's t with the \
         fewest degrees of freedom among them (they share one seed spread); a measure \
         differs over the campaign at p < 0.0027. Phases: the heap residual's mean in the start-up, the \
         measured curve's linear part and the tail, in band widths (docs/DIAGNOSE.md).\n"
    );
    super::report_effects::what_is_missing(&mut s, d, img)?;
    let _ = writeln!(s, "## The runs\n");
    for t in twins {
        let _ = writeln!(
            s,
            "### {}\n\n{}\n",
            t.id,
            img(&format!("twin/{}/twin.png", t.id))?
        );
    }
    Ok(s)
}

/// Writes `diagnosis.md`, `diagnosis.html`, `heatmap.png` and the JSON into `out` (the
/// twin's files are already in `out/twin/`).
pub fn write(
    out: &Path,
    d: &Diagnosis,
    twins: &[RunTwin],
    ranked: Option<&Ranked>,
    json: &Path,
) -> Result<()> {
    super::heatmap::png(&out.join("heatmap.png"), d)?;
    if let Some(r) = ranked {
        super::gallery::png(&out.join("signatures.png"), r)?;
    }
    let md = markdown(d, twins, &|p| Ok(format!("![{p}]({p})")))?;
    write_whole(&out.join("diagnosis.md"), &md)?;
    let embedded = markdown(d, twins, &|p| {
        let bytes = std::fs::read(out.join(p))
            .with_context(|| format!("cannot read {}", out.join(p).display()))?;
        Ok(format!(
            "<img alt=\"{p}\" src=\"data:image/png;base64,{}\">",
            base64::engine::general_purpose::STANDARD.encode(bytes)
        ))
    })?;
    write_whole(&out.join("diagnosis.html"), &html(&embedded))?;
    let text = serde_json::to_string_pretty(d).context("serialising the diagnosis")?;
    write_whole(json, &text)
}

/// A page from the Markdown: headings, tables and paragraphs, which is all it holds.
fn html(md: &str) -> String {
    let esc = |s: &str| {
        s.replace('&', "&amp;")
            .replace('<', "&lt;")
            .replace('>', "&gt;")
    };
    let inline = |s: &str| {
        // images are already HTML; bold is the only emphasis the report uses
        let mut out = String::new();
        for (k, part) in s.split("**").enumerate() {
            let part = if part.contains("<img ") {
                part.to_string()
            } else {
                esc(part)
            };
            if k % 2 == 1 {
                let _ = write!(out, "<b>{part}</b>");
            } else {
                out.push_str(&part);
            }
        }
        out
    };
    let mut h = String::from(
        "<!doctype html><html><head><meta charset=\"utf-8\"><title>vibrotwin diagnosis</title>\
         <style>body{font-family:sans-serif;max-width:1100px;margin:2em auto}\
         table{border-collapse:collapse}td,th{border:1px solid #bbb;padding:3px 8px}\
         img{max-width:100%}</style></head><body>\n",
    );
    let mut in_table = false;
    for line in md.lines() {
        if line.starts_with('|') {
            if line.starts_with("|---") {
                continue;
            }
            if !in_table {
                h.push_str("<table>\n");
                in_table = true;
            }
            let cells: Vec<&str> = line.trim_matches('|').split('|').map(str::trim).collect();
            h.push_str("<tr>");
            for c in cells {
                let _ = write!(h, "<td>{}</td>", inline(c));
            }
            h.push_str("</tr>\n");
            continue;
        }
        if in_table {
            h.push_str("</table>\n");
            in_table = false;
        }
        if let Some(t) = line.strip_prefix("### ") {
            let _ = writeln!(h, "<h3>{}</h3>", inline(t));
        } else if let Some(t) = line.strip_prefix("## ") {
            let _ = writeln!(h, "<h2>{}</h2>", inline(t));
        } else if let Some(t) = line.strip_prefix("# ") {
            let _ = writeln!(h, "<h1>{}</h1>", inline(t));
        } else if !line.trim().is_empty() {
            let _ = writeln!(h, "<p>{}</p>", inline(line));
        }
    }
    if in_table {
        h.push_str("</table>\n");
    }
    h.push_str("</body></html>\n");
    h
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_page_has_the_tables_and_escapes_text() {
        let h = html("# T\n\n**Verdict: x.** a < b\n\n| a | b |\n|---|---|\n| 1 | **2** |\n\n<img src=\"q\">\n");
        assert!(h.contains("<h1>T</h1>"));
        assert!(h.contains("<b>Verdict: x.</b> a &lt; b"));
        assert!(h.contains("<tr><td>1</td><td><b>2</b></td></tr>"));
        assert!(h.contains("<img src=\"q\">"), "{h}");
        assert_eq!(h.matches("<table>").count(), 1);
    }
}
