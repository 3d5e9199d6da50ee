//! Layout: font sizes and spacings scaled to the image, and a chart's margins
//! and label areas.

use plotters::coord::Shift;
use plotters::prelude::*;

use super::axes::{TickFormat, TICK_MARK};
use super::font::{font, text_height};

/// Font sizes and spacings derived from the image size, in drawing pixels
/// (output pixels times the supersampling factor).
#[derive(Debug, Clone, Copy)]
pub(super) struct Metrics {
    /// Title font size.
    pub(super) title: f64,
    /// Axis label font size.
    pub(super) desc: f64,
    /// Tick label font size.
    pub(super) tick: f64,
    /// Legend font size.
    pub(super) legend: f64,
    /// Outer margin.
    pub(super) margin: u32,
    /// Size scale including the supersampling factor.
    scale: f64,
    /// Supersampling factor (drawing pixels per output pixel).
    pub(super) ss: u32,
}

impl Metrics {
    /// `width` x `height` are drawing pixels, `ss` drawing pixels per output
    /// pixel.
    pub(super) fn new(width: u32, height: u32, ss: u32) -> Self {
        let ss = ss.max(1);
        let (w, h) = (f64::from(width / ss), f64::from(height / ss));
        let s = (w.min(1.4 * h) / 800.0).clamp(0.85, 3.0) * f64::from(ss);
        Metrics {
            title: 22.0 * s,
            desc: 17.0 * s,
            tick: 15.0 * s,
            legend: 15.0 * s,
            margin: (14.0 * s).round() as u32,
            scale: s,
            ss,
        }
    }

    /// A size given for an 800 px figure, scaled to this one.
    pub(super) fn px(&self, base: f64) -> u32 {
        (base * self.scale).round().max(1.0) as u32
    }

    /// A width given in output pixels (user line widths), in drawing pixels.
    pub(super) fn out(&self, px: u32) -> u32 {
        px.clamp(1, 64) * self.ss
    }

    /// Length of the tick marks in drawing pixels.
    pub(super) fn tick_mark(&self) -> u32 {
        TICK_MARK * self.ss
    }
}

/// Layout of a chart's margins and label areas in pixels.
#[derive(Debug, Clone, Copy)]
pub(super) struct ChartLayout {
    /// Margin on the top, left and bottom.
    pub(super) margin: u32,
    /// Margin on the right (room for the last x tick label).
    pub(super) margin_right: u32,
    /// Height of the x label area.
    pub(super) x_area: u32,
    /// Width of the y label area.
    pub(super) y_area: u32,
}

impl ChartLayout {
    #[allow(clippy::too_many_arguments)]
    /// The layout for tick formats `xf`, `yf` and axis labels `x_desc`,
    /// `y_desc` on a `width` x `height` drawing.
    pub(super) fn compute<DB: DrawingBackend>(
        area: &DrawingArea<DB, Shift>,
        m: &Metrics,
        xf: &TickFormat,
        yf: &TickFormat,
        x_desc: &str,
        y_desc: &str,
        width: u32,
        height: u32,
    ) -> Self {
        let tick_style = font(m.tick);
        let desc_style = font(m.desc);
        let (xw, xh) = xf.max_label_size(area, &tick_style);
        let (yw, _) = yf.max_label_size(area, &tick_style);
        let gap = m.px(6.0);
        let label_dist = 2 * m.tick_mark();
        let x_desc_h = text_height(area, x_desc, &desc_style);
        let y_desc_h = text_height(area, y_desc, &desc_style);
        let x_area = label_dist + xh + gap + if x_desc_h > 0 { x_desc_h + gap } else { 0 };
        let y_area = label_dist + yw + gap + if y_desc_h > 0 { y_desc_h + gap } else { 0 };
        // Keep at least 40 % of each side for the plotting area.
        let x_area = x_area.min(height * 3 / 10);
        let y_area = y_area.min(width * 3 / 10);
        let margin = m.margin.min(width / 10).min(height / 10);
        let margin_right = margin.max(xw / 2 + gap).min(width / 10);
        ChartLayout { margin, margin_right, x_area, y_area }
    }
}
