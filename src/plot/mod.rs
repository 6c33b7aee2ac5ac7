//! Pictures (PNG) drawn with plotters: one place that sets up the text font, so that a
//! plot renders the same on a clean machine with no system fonts (the font is DejaVu
//! Sans, embedded in the binary).

use anyhow::{anyhow, Result};
use plotters::style::FontStyle;
use std::sync::OnceLock;

/// The family name plots draw text in.
pub const FONT: &str = "sans-serif";

/// Registers the embedded font once; every plotting function calls this first.
pub fn fonts() -> Result<()> {
    static DONE: OnceLock<bool> = OnceLock::new();
    let ok = *DONE.get_or_init(|| {
        plotters::style::register_font(FONT, FontStyle::Normal, dejavu::sans::regular()).is_ok()
            && plotters::style::register_font(FONT, FontStyle::Bold, dejavu::sans::bold()).is_ok()
    });
    if ok {
        Ok(())
    } else {
        Err(anyhow!("the embedded plot font could not be loaded"))
    }
}

/// A plotting backend's error, with the file it was drawing.
pub fn err<E: std::fmt::Display>(path: &std::path::Path) -> impl Fn(E) -> anyhow::Error + '_ {
    move |e| anyhow!("{}: cannot draw the plot: {e}", path.display())
}
