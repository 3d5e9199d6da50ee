//! Text: the embedded DejaVu Sans font, its registration with plotters, text
//! styles and text measurement.

use std::sync::OnceLock;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::FontStyle;

use super::error::PlotError;

/// Font family name under which the embedded font is registered.
const FONT_FAMILY: &str = "sans-serif";

/// The embedded DejaVu Sans font (Bitstream Vera licence, see
/// `assets/fonts/LICENSE-DejaVu.txt`).
static DEJAVU_SANS: &[u8] = include_bytes!("../../../assets/fonts/DejaVuSans.ttf");

/// Registers the embedded font under [`FONT_FAMILY`] once per process.
pub(super) fn ensure_font() -> Result<(), PlotError> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok =
        *REGISTERED.get_or_init(|| plotters::style::register_font(FONT_FAMILY, FontStyle::Normal, DEJAVU_SANS).is_ok());
    if ok {
        Ok(())
    } else {
        Err(PlotError::Font("the embedded DejaVu Sans font could not be parsed".to_string()))
    }
}

/// Black text of the embedded font at `size` px.
pub(super) fn font(size: f64) -> TextStyle<'static> {
    TextStyle::from((FONT_FAMILY, size).into_font()).color(&BLACK)
}

/// Text height in pixels of `text` in `style` (0 for empty text).
pub(super) fn text_height<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, text: &str, style: &TextStyle) -> u32 {
    if text.trim().is_empty() {
        return 0;
    }
    area.estimate_text_size(text, style).map(|(_, h)| h).unwrap_or(0)
}

/// Estimates text sizes without a drawing area (the font must be registered).
pub(super) fn measure(text: &str, style: &TextStyle) -> (u32, u32) {
    if text.is_empty() {
        return (0, 0);
    }
    style
        .font
        .layout_box(text)
        .map(|((x0, y0), (x1, y1))| ((x1 - x0).max(0) as u32, (y1 - y0).max(0) as u32))
        .unwrap_or((0, 0))
}
