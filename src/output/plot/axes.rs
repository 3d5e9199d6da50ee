//! Axes: ranges (automatic with a margin, fixed ones made usable), tick
//! positions and labels, the mesh's tick counts and colours.

use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;

use super::geometry::usable;

/// Relative margin added on each side of automatic axis ranges.
pub(super) const AUTO_MARGIN: f64 = 0.05;
/// Maximum number of labelled ticks per axis.
pub(super) const N_X_TICKS: usize = 10;
/// Maximum number of labelled ticks per axis.
pub(super) const N_Y_TICKS: usize = 10;
/// Maximum number of minor mesh lines between two major ones.
pub(super) const LIGHT_LINES: usize = 4;
/// Length of the tick marks in output pixels.
pub(super) const TICK_MARK: u32 = 5;

/// Colour of the major mesh lines.
pub(super) const MESH_BOLD: RGBColor = RGBColor(205, 205, 205);
/// Colour of the minor mesh lines.
pub(super) const MESH_LIGHT: RGBColor = RGBColor(238, 238, 238);

/// Widens a range that is too small for plotters' tick generation.
pub(super) fn widen_if_degenerate(lo: f64, hi: f64) -> (f64, f64) {
    let mag = lo.abs().max(hi.abs());
    let min_span = (mag * 1e-9).max(1e-290);
    if hi - lo >= min_span {
        return (lo, hi);
    }
    let c = 0.5 * (lo + hi);
    let half = if mag < 1e-290 { 1.0 } else { 0.1 * mag };
    (c - half, c + half)
}

/// Automatic range from data bounds: 5 % margin, 0..1 when empty.
pub(super) fn auto_range(b: Option<(f64, f64)>) -> (f64, f64) {
    match b {
        None => (0.0, 1.0),
        Some((lo, hi)) => {
            let (lo, hi) = widen_if_degenerate(lo, hi);
            let m = AUTO_MARGIN * (hi - lo);
            (lo - m, hi + m)
        }
    }
}

/// A user supplied range made usable, or `None` to fall back to automatic.
pub(super) fn sanitize_fixed(r: Option<(f64, f64)>) -> Option<(f64, f64)> {
    let (a, b) = r?;
    if !usable(a) || !usable(b) {
        return None;
    }
    Some(widen_if_degenerate(a.min(b), a.max(b)))
}

/// Formats tick values of one axis consistently.
#[derive(Debug, Clone)]
pub(super) struct TickFormat {
    /// Distance between ticks.
    step: f64,
    /// Scientific notation (`1.5e9`) instead of plain decimals.
    sci: bool,
    /// The tick values plotters will label.
    pub(super) ticks: Vec<f64>,
}

impl TickFormat {
    /// The ticks plotters will draw for `range` with at most `n` labels, and
    /// their notation.
    pub(super) fn new(range: (f64, f64), n: usize) -> Self {
        let coord: RangedCoordf64 = (range.0..range.1).into();
        let ticks = coord.key_points(n);
        let span = (range.1 - range.0).abs();
        let mut step = if ticks.len() >= 2 { (ticks[1] - ticks[0]).abs() } else { span / n.max(1) as f64 };
        if !(step.is_finite() && step > 0.0) {
            step = 1.0;
        }
        let mag = range.0.abs().max(range.1.abs());
        let sci = mag >= 1e5 || (mag < 1e-3 && mag > 0.0);
        TickFormat { step, sci, ticks }
    }

    /// The label of tick value `v` (empty for a non-finite value).
    pub(super) fn format(&self, v: f64) -> String {
        if !v.is_finite() {
            return String::new();
        }
        if v.abs() < self.step * 1e-6 {
            return "0".to_string();
        }
        let step_exp = (self.step.log10() + 1e-9).floor() as i32;
        if self.sci {
            let exp = (v.abs().log10() + 1e-9).floor() as i32;
            let digits = (exp - step_exp).clamp(0, 15) as usize;
            let s = format!("{v:.digits$e}");
            match s.split_once('e') {
                Some((mant, e)) => {
                    let mant = if mant.contains('.') { mant.trim_end_matches('0').trim_end_matches('.') } else { mant };
                    format!("{mant}e{e}")
                }
                None => s,
            }
        } else {
            let digits = (-step_exp).clamp(0, 15) as usize;
            format!("{v:.digits$}")
        }
    }

    /// Width and height in pixels of the widest and tallest tick label.
    pub(super) fn max_label_size<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        style: &TextStyle,
    ) -> (u32, u32) {
        self.ticks
            .iter()
            .filter_map(|&t| area.estimate_text_size(&self.format(t), style).ok())
            .fold((0, 0), |(w, h), (tw, th)| (w.max(tw), h.max(th)))
    }
}
