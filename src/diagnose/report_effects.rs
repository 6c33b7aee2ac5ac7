//! The report's "What is missing" section: the re-tuning, the ranking with strengths,
//! intervals and confusable sets, the signature gallery, the next experiment, and after
//! `--apply` the errors before and after.

use super::Diagnosis;
use anyhow::Result;
use std::fmt::Write as _;

/// Appends the section to `s`.
pub fn what_is_missing(
    s: &mut String,
    d: &Diagnosis,
    img: &dyn Fn(&str) -> Result<String>,
) -> Result<()> {
    let _ = writeln!(s, "## What is missing\n");
    let Some(fit) = &d.fit else {
        let _ = writeln!(
            s,
            "No candidate effect was tried (`--candidates none`): the tables above say where \
             the model fails, not why.\n"
        );
        return Ok(());
    };
    let _ = writeln!(
        s,
        "{} residuals (run × measure). As the model stands: χ² {:.1}. After re-tuning the \
         base parameters within their calibration's spread: χ² {:.1} on {:.1} degrees of \
         freedom, p {:.2e}.\n",
        fit.residuals, fit.chi2_as_is, fit.chi2_retuned, fit.dof_retuned, fit.p_retuned
    );
    if !fit.retuning.is_empty() {
        let _ = writeln!(
            s,
            "| base parameter | re-tuning absorbs | sd |\n|---|---:|---:|"
        );
        for r in &fit.retuning {
            let _ = writeln!(s, "| {} | {:+.4} | {:.4} |", r.parameter, r.change, r.sd);
        }
        let _ = writeln!(s);
    } else if let Some(r) = &d.reference {
        let _ = writeln!(
            s,
            "The base parameters were calibrated on the reference campaign {} and held \
             there (model file {}):\n\n| base parameter | calibration's change | sd |\n|---|---:|---:|",
            r.campaign, r.model_file
        );
        for c in &r.calibrated {
            let _ = writeln!(s, "| {} | {:+.4} | {:.4} |", c.parameter, c.change, c.sd);
        }
        let _ = writeln!(s);
    } else {
        let _ = writeln!(
            s,
            "The base parameters were calibrated on the reference campaign and held there.\n"
        );
    }
    if !d.ranking.is_empty() {
        let _ = writeln!(
            s,
            "| rank | effect | share explained | strength | 95 % interval | significant | residual left (p) | confusable with |"
        );
        let _ = writeln!(s, "|---:|---|---:|---:|---|---|---:|---|");
        for (k, c) in d.ranking.iter().enumerate() {
            let _ = writeln!(
                s,
                "| {} | {} ({}) | {:.0} % | {:.5}{} | [{:.5}, {:.5}] | {} | {:.3} | {} |",
                k + 1,
                c.effect,
                c.strength_unit,
                100.0 * c.share_explained,
                c.strength,
                if c.at_bound { " (at bound)" } else { "" },
                c.interval[0],
                c.interval[1],
                if c.significant { "**yes**" } else { "no" },
                c.remaining_p,
                if c.confusable_with.is_empty() {
                    "-".into()
                } else {
                    c.confusable_with.join(", ")
                }
            );
        }
        let _ = writeln!(s, "\n{}\n", img("signatures.png")?);
    }
    if !fit.not_visible.is_empty() {
        let _ = writeln!(
            s,
            "Not visible on this campaign (their signature at the probe strength does not \
             stand out of the seed noise): {}.\n",
            fit.not_visible.join(", ")
        );
    }
    if !fit.left.is_empty() {
        let _ = writeln!(s, "What is left beyond 2 σ after the best fit:\n");
        let _ = writeln!(s, "| run | measure | z |\n|---|---|---:|");
        for r in &fit.left {
            let _ = writeln!(s, "| {} | {} | {:+.1} |", r.run_id, r.measure, r.z);
        }
        let _ = writeln!(s);
    }
    if let Some(n) = &d.next_experiment {
        let _ = writeln!(
            s,
            "**Next experiment:** A {:.2} mm, f {:.0} Hz (Γ {:.2}), to tell {} (expected \
             separation {:.1} σ; {}). Measurements that isolate them: {}.\n",
            n.amplitude_mm,
            n.frequency_hz,
            n.gamma,
            n.tells_apart.join(" from "),
            n.expected_separation_sigma,
            n.basis,
            n.measurements.join("; ")
        );
    }
    if let Some(a) = &d.apply {
        let _ = writeln!(
            s,
            "## Applied: {}\n\nStrength {:.5} ± {:.5}, with {}; the model is written to \
             `{}` (`vibrotwin twin --model` takes it).\n",
            a.effect,
            a.strength,
            a.strength_sd,
            a.base_changes
                .iter()
                .map(|c| format!("{} {:+.4}", c.parameter, c.change))
                .collect::<Vec<_>>()
                .join(", "),
            a.model_file
        );
        let _ = writeln!(
            s,
            "| run | error before | after | held out, after |\n|---|---:|---:|---:|"
        );
        for r in &a.runs {
            let _ = writeln!(
                s,
                "| {} | {:.2} | {:.2} | {:.2} |",
                r.run, r.before, r.after, r.held_out_after
            );
        }
        let _ = writeln!(
            s,
            "| **all** | {:.2} | {:.2} | {:.2} (before {:.2}) |\n\nErrors are RMS z over the \
             measures, in the base twin's sigmas; held out: each operating point rerun with \
             the fit made without it.\n",
            a.error_before, a.error_after, a.held_out_after, a.held_out_before
        );
    }
    Ok(())
}
