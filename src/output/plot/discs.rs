//! Disc figures: a particle sample drawn as filled discs and segments, at equal
//! aspect ratio.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::axes::{
    widen_if_degenerate, TickFormat, AUTO_MARGIN, LIGHT_LINES, MESH_BOLD, MESH_LIGHT, N_X_TICKS, N_Y_TICKS,
};
use super::backend::{supersample_for, write_atomically, Format, Painter};
use super::error::{backend_err, check_size, guard, PlotError, MAX_SIDE, MIN_SIDE};
use super::font::{ensure_font, font, measure};
use super::geometry::{clip_segment, rgb, usable, usable_pt, Bounds, Rect};
use super::layout::{ChartLayout, Metrics};
use super::model::{Disc, Segment};

/// Renders a particle sample: filled discs (centre x, y, radius, fill colour)
/// and line segments (x0, y0, x1, y1, colour, width) drawn over them, e.g. a
/// packing with broken bonds marked.
///
/// The aspect ratio is equal (1 m in x is as long as 1 m in y). The image is
/// `width` px wide; its height is derived from the data bounds (clamped so
/// that it stays between 64 px and 4 x `width`, the data range being widened
/// to keep the aspect ratio when clamped). The title is drawn above the plot
/// when non-empty and the axes are labelled `x (m)` and `y (m)`. The format
/// follows the extension of `path` (.png or .svg) and the file is written
/// atomically as in [`super::render`].
pub fn render_discs(
    title: &str,
    discs: &[Disc],
    segments: &[Segment],
    path: &Path,
    width: u32,
) -> Result<(), PlotError> {
    let format = Format::from_path(path)?;
    check_size(width, MIN_SIDE)?;
    ensure_font()?;
    // The height is only known after the layout: decide on supersampling
    // for a square image and draw without it if the image is much taller.
    let mut ss = supersample_for(format, (width, width));
    let mut painter = guard(|| DiscPainter::new(title, discs, segments, width, ss))?;
    let mut size = (width, painter.height / ss);
    if ss > 1 && supersample_for(format, size) == 1 {
        ss = 1;
        painter = guard(|| DiscPainter::new(title, discs, segments, width, 1))?;
        size = (width, painter.height);
    }
    check_size(size.0, size.1)?;
    write_atomically(path, format, size, ss, &painter)
}

/// Everything needed to draw a disc figure, computed before the image size
/// is known to the backend (the height depends on the data).
pub(super) struct DiscPainter<'d> {
    title: &'d str,
    discs: &'d [Disc],
    segments: &'d [Segment],
    /// Drawing height (output height times the supersampling factor).
    pub(super) height: u32,
    pub(super) title_h: u32,
    metrics: Metrics,
    pub(super) layout: ChartLayout,
    pub(super) xr: (f64, f64),
    pub(super) yr: (f64, f64),
    /// Pixels per data unit (the same in x and y).
    pub(super) px_per_unit: f64,
}

impl<'d> DiscPainter<'d> {
    /// Data ranges, layout and height for an output `out_width` px wide drawn
    /// `ss` times larger.
    pub(super) fn new(
        title: &'d str,
        discs: &'d [Disc],
        segments: &'d [Segment],
        out_width: u32,
        ss: u32,
    ) -> Result<Self, PlotError> {
        let ss = ss.max(1);
        // Drawing width (output width times the supersampling factor).
        let width = out_width * ss;
        // Data bounds.
        let mut bx = Bounds::new();
        let mut by = Bounds::new();
        for d in discs.iter().filter(|d| disc_usable(d)) {
            let r = d.r.abs();
            bx.add(d.x - r);
            bx.add(d.x + r);
            by.add(d.y - r);
            by.add(d.y + r);
        }
        for s in segments.iter().filter(|s| segment_usable(s)) {
            bx.add(s.x0);
            bx.add(s.x1);
            by.add(s.y0);
            by.add(s.y1);
        }
        let (mut xr, mut yr) = match (bx.get(), by.get()) {
            (Some(x), Some(y)) => (x, y),
            _ => ((0.0, 1.0), (0.0, 1.0)),
        };
        // Equal margins in both directions, sized from the larger extent.
        let big = (xr.1 - xr.0).max(yr.1 - yr.0);
        if big < (xr.0.abs().max(xr.1.abs()).max(yr.0.abs()).max(yr.1.abs()) * 1e-9).max(1e-290) {
            xr = widen_if_degenerate(xr.0, xr.1);
            yr = widen_if_degenerate(yr.0, yr.1);
        } else {
            let m = AUTO_MARGIN * big;
            xr = widen_if_degenerate(xr.0 - m, xr.1 + m);
            yr = widen_if_degenerate(yr.0 - m, yr.1 + m);
        }

        // Provisional layout: label areas from the provisional tick labels.
        let metrics = Metrics::new(width, width, ss);
        let tick_style = font(metrics.tick);
        let desc_style = font(metrics.desc);
        let title_h =
            if title.trim().is_empty() { 0 } else { measure(title, &font(metrics.title)).1 + 2 * metrics.px(8.0) };
        let layout = disc_layout(&metrics, xr, yr, width, &tick_style, &desc_style);

        // Plotting area width, then the height that keeps 1:1 aspect.
        let pw = width.saturating_sub(layout.margin + layout.margin_right + layout.y_area).max(2);
        let ratio = (yr.1 - yr.0) / (xr.1 - xr.0);
        let fixed_h = title_h + 2 * layout.margin + layout.x_area;
        let max_ph = (4 * width).min(MAX_SIDE * ss).saturating_sub(fixed_h).max(2);
        let min_ph = (MIN_SIDE * ss).saturating_sub(fixed_h).max(32 * ss).min(max_ph);
        let ideal = (f64::from(pw - 1) * ratio).round() + 1.0;
        let mut ph =
            if ideal.is_finite() { (ideal.clamp(f64::from(min_ph), f64::from(max_ph))) as u32 } else { max_ph };
        // The drawing height must be a whole number of output pixels.
        ph -= (fixed_h + ph) % ss;
        // Widen one range so that both axes have the same scale exactly.
        let k = f64::from(ph - 1) / f64::from(pw - 1);
        let (dx, dy) = (xr.1 - xr.0, yr.1 - yr.0);
        if dy < dx * k {
            let c = 0.5 * (yr.0 + yr.1);
            yr = (c - 0.5 * dx * k, c + 0.5 * dx * k);
        } else {
            let c = 0.5 * (xr.0 + xr.1);
            xr = (c - 0.5 * dy / k, c + 0.5 * dy / k);
        }
        let px_per_unit = f64::from(pw - 1) / (xr.1 - xr.0);
        let height = fixed_h + ph;
        Ok(DiscPainter { title, discs, segments, height, title_h, metrics, layout, xr, yr, px_per_unit })
    }
}

/// Whether a disc has a usable centre and radius.
fn disc_usable(d: &Disc) -> bool {
    usable(d.x) && usable(d.y) && usable(d.r)
}

/// Whether both ends of a segment are usable.
fn segment_usable(s: &Segment) -> bool {
    usable_pt((s.x0, s.y0)) && usable_pt((s.x1, s.y1))
}

/// Label areas of a disc figure (computed without a drawing area).
fn disc_layout(
    m: &Metrics,
    xr: (f64, f64),
    yr: (f64, f64),
    width: u32,
    tick_style: &TextStyle,
    desc_style: &TextStyle,
) -> ChartLayout {
    let xf = TickFormat::new(xr, N_X_TICKS);
    let yf = TickFormat::new(yr, N_Y_TICKS);
    let max_size = |f: &TickFormat| {
        f.ticks
            .iter()
            .map(|&t| measure(&f.format(t), tick_style))
            .fold((0, 0), |(w, h), (tw, th)| (w.max(tw), h.max(th)))
    };
    let (xw, xh) = max_size(&xf);
    // The y range may still grow a little; allow for one more character.
    let (yw, _) = max_size(&yf);
    let yw = yw + measure("0", tick_style).0;
    let gap = m.px(6.0);
    let label_dist = 2 * m.tick_mark();
    let desc_h = measure("x (m)", desc_style).1;
    let margin = m.margin.min(width / 10);
    ChartLayout {
        margin,
        margin_right: margin.max(xw / 2 + gap).min(width / 10),
        x_area: label_dist + xh + 2 * gap + desc_h,
        y_area: (label_dist + yw + 2 * gap + desc_h).min(width * 3 / 10),
    }
}

impl Painter for DiscPainter<'_> {
    fn paint<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>, _ss: u32) -> Result<(), PlotError> {
        // The layout (and its supersampling factor) was fixed in `new`.
        root.fill(&WHITE).map_err(backend_err)?;
        let m = &self.metrics;
        let (w, _) = root.dim_in_pixel();
        let (top, rest) = root.split_vertically(self.title_h);
        if self.title_h > 0 {
            let style = font(m.title).pos(Pos::new(HPos::Center, VPos::Center));
            top.draw_text(self.title, &style, ((w / 2) as i32, (self.title_h / 2) as i32)).map_err(backend_err)?;
        }
        let l = &self.layout;
        let mut chart = ChartBuilder::on(&rest)
            .margin(l.margin)
            .margin_right(l.margin_right)
            .x_label_area_size(l.x_area)
            .y_label_area_size(l.y_area)
            .build_cartesian_2d(self.xr.0..self.xr.1, self.yr.0..self.yr.1)
            .map_err(backend_err)?;
        let xf = TickFormat::new(self.xr, N_X_TICKS);
        let yf = TickFormat::new(self.yr, N_Y_TICKS);
        let x_fmt = |v: &f64| xf.format(*v);
        let y_fmt = |v: &f64| yf.format(*v);
        chart
            .configure_mesh()
            .x_labels(N_X_TICKS)
            .y_labels(N_Y_TICKS)
            .x_label_formatter(&x_fmt)
            .y_label_formatter(&y_fmt)
            .bold_line_style(MESH_BOLD.stroke_width(m.ss))
            .light_line_style(MESH_LIGHT.stroke_width(m.ss))
            .max_light_lines(LIGHT_LINES)
            .axis_style(BLACK.stroke_width(m.ss))
            .set_all_tick_mark_size(m.tick_mark())
            .label_style(font(m.tick))
            .axis_desc_style(font(m.desc))
            .x_desc("x (m)")
            .y_desc("y (m)")
            .draw()
            .map_err(backend_err)?;

        let (pw, ph) = chart.plotting_area().dim_in_pixel();
        let r_cap = f64::from(2 * (pw + ph));
        let r_min = f64::from(m.ss);
        let ss = m.ss;
        let ppu = self.px_per_unit;
        chart
            .draw_series(self.discs.iter().filter(|d| disc_usable(d)).map(move |d| {
                let r_px = (d.r.abs() * ppu).round().clamp(r_min, r_cap) as u32;
                let fill = rgb(d.fill);
                let edge = RGBColor(
                    (f64::from(fill.0) * 0.55) as u8,
                    (f64::from(fill.1) * 0.55) as u8,
                    (f64::from(fill.2) * 0.55) as u8,
                );
                let edge = if r_px >= 4 * ss { edge } else { fill };
                EmptyElement::at((d.x, d.y))
                    + Circle::new((0, 0), r_px, fill.filled())
                    + Circle::new((0, 0), r_px, edge.stroke_width(ss))
            }))
            .map_err(backend_err)?;
        let clip = Rect::new(self.xr, self.yr);
        chart
            .draw_series(self.segments.iter().filter(|s| segment_usable(s)).filter_map(|s| {
                clip_segment((s.x0, s.y0), (s.x1, s.y1), &clip)
                    .map(|(a, b, _, _)| PathElement::new(vec![a, b], rgb(s.color).stroke_width(m.out(s.width))))
            }))
            .map_err(backend_err)?;
        Ok(())
    }
}
