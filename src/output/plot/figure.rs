//! Line figures ([`Figure`]): their axis ranges and their drawing.

use std::path::Path;

use plotters::chart::SeriesAnno;
use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;

use super::axes::{auto_range, sanitize_fixed, TickFormat, LIGHT_LINES, MESH_BOLD, MESH_LIGHT, N_X_TICKS, N_Y_TICKS};
use super::backend::{supersample_for, write_atomically, Format, Painter};
use super::error::{backend_err, check_size, PlotError};
use super::font::{ensure_font, font};
use super::geometry::{clip_polyline, clip_segment, line_ends, rgb, series_points, usable_pt, Bounds, Pt, Rect};
use super::layout::{ChartLayout, Metrics};
use super::model::Figure;

/// Renders the figure to `path`; the format follows the extension (.png or
/// .svg, case-insensitive), size width x height px.
///
/// The file is written under a temporary name in the same folder (a hidden
/// name ending in the same extension, e.g. `.name.<pid>-<n>.tmp.png`) and
/// renamed into place, so a reader never sees a half-written file. On error
/// the temporary file is removed and an existing file at `path` is left
/// untouched. The destination folder must exist.
///
/// PNG output is drawn at twice the resolution and averaged down, which
/// anti-aliases curves, circles and text (for images up to 16 Mpx; larger
/// ones are drawn directly). SVG output keeps text as `<text>` elements with
/// `font-family="sans-serif"`, so it is rendered with the viewer's fonts;
/// PNG output uses the embedded DejaVu Sans.
///
/// Accepted sizes: each side 64..=16384 px and at most 64 Mpx in all,
/// otherwise [`PlotError::InvalidSize`].
pub fn render(fig: &Figure, path: &Path, width: u32, height: u32) -> Result<(), PlotError> {
    let format = Format::from_path(path)?;
    check_size(width, height)?;
    ensure_font()?;
    let size = (width, height);
    let ss = supersample_for(format, size);
    write_atomically(path, format, size, ss, &FigurePainter { fig })
}

/// The x and y ranges of a figure.
pub(super) fn figure_ranges(fig: &Figure) -> ((f64, f64), (f64, f64)) {
    let fx = sanitize_fixed(fig.x_range);
    let fy = sanitize_fixed(fig.y_range);
    if let (Some(x), Some(y)) = (fx, fy) {
        return (x, y);
    }
    let open = (-f64::MAX, f64::MAX);
    let filter = Rect::new(fx.unwrap_or(open), fy.unwrap_or(open));
    let mut bx = Bounds::new();
    let mut by = Bounds::new();
    let mut add = |p: Pt| {
        bx.add(p.0);
        by.add(p.1);
    };
    for s in &fig.series {
        for run in clip_polyline(series_points(s), &filter) {
            run.into_iter().for_each(&mut add);
        }
    }
    for l in &fig.lines {
        if let Some((a, b)) = line_ends(l) {
            if let Some((a, b, _, _)) = clip_segment(a, b, &filter) {
                add(a);
                add(b);
            }
        }
    }
    for m in &fig.markers {
        let p = (m.x, m.y);
        if usable_pt(p) && filter.contains(p) {
            add(p);
        }
    }
    (fx.unwrap_or_else(|| auto_range(bx.get())), fy.unwrap_or_else(|| auto_range(by.get())))
}

/// Draws a [`Figure`] (the [`Painter`] of [`render`]).
struct FigurePainter<'f, 'a> {
    fig: &'f Figure<'a>,
}

impl Painter for FigurePainter<'_, '_> {
    fn paint<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>, ss: u32) -> Result<(), PlotError> {
        draw_figure(root, self.fig, ss)
    }
}

/// Adds a legend entry showing a short solid line.
fn line_legend<DB: DrawingBackend>(anno: &mut SeriesAnno<'_, DB>, label: &str, style: ShapeStyle, len: i32) {
    anno.label(label).legend(move |(x, y)| PathElement::new(vec![(x, y), (x + len, y)], style));
}

/// Draws the whole line figure on `root`, `ss` drawing pixels per output pixel.
fn draw_figure<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, fig: &Figure, ss: u32) -> Result<(), PlotError> {
    root.fill(&WHITE).map_err(backend_err)?;
    let (w, h) = root.dim_in_pixel();
    let m = Metrics::new(w, h, ss);
    let (xr, yr) = figure_ranges(fig);
    let xf = TickFormat::new(xr, N_X_TICKS);
    let yf = TickFormat::new(yr, N_Y_TICKS);
    let layout = ChartLayout::compute(root, &m, &xf, &yf, &fig.x_label, &fig.y_label, w, h);

    let mut builder = ChartBuilder::on(root);
    builder
        .margin(layout.margin)
        .margin_right(layout.margin_right)
        .x_label_area_size(layout.x_area)
        .y_label_area_size(layout.y_area);
    if !fig.title.trim().is_empty() {
        builder.caption(&fig.title, font(m.title));
    }
    let mut chart = builder.build_cartesian_2d(xr.0..xr.1, yr.0..yr.1).map_err(backend_err)?;

    let x_fmt = |v: &f64| xf.format(*v);
    let y_fmt = |v: &f64| yf.format(*v);
    {
        let mut mesh = chart.configure_mesh();
        mesh.x_labels(N_X_TICKS)
            .y_labels(N_Y_TICKS)
            .x_label_formatter(&x_fmt)
            .y_label_formatter(&y_fmt)
            .bold_line_style(MESH_BOLD.stroke_width(m.ss))
            .light_line_style(MESH_LIGHT.stroke_width(m.ss))
            .max_light_lines(LIGHT_LINES)
            .axis_style(BLACK.stroke_width(m.ss))
            .set_all_tick_mark_size(m.tick_mark())
            .label_style(font(m.tick))
            .axis_desc_style(font(m.desc));
        if !fig.x_label.trim().is_empty() {
            mesh.x_desc(fig.x_label.as_str());
        }
        if !fig.y_label.trim().is_empty() {
            mesh.y_desc(fig.y_label.as_str());
        }
        mesh.draw().map_err(backend_err)?;
    }

    let clip = Rect::new(xr, yr);
    let legend_len = m.px(24.0) as i32;
    let mut any_label = false;

    // Curves.
    for s in &fig.series {
        let style = rgb(s.color).stroke_width(m.out(s.width));
        let runs = clip_polyline(series_points(s), &clip);
        let dot = (style.stroke_width as f64 * 0.5 + 1.0).round() as u32;
        let mut pending = !s.label.trim().is_empty();
        for run in &runs {
            let anno = if run.len() == 1 {
                chart.draw_series(std::iter::once(Circle::new(run[0], dot, style.filled()))).map_err(backend_err)?
            } else {
                chart.draw_series(std::iter::once(PathElement::new(run.clone(), style))).map_err(backend_err)?
            };
            if pending {
                pending = false;
                any_label = true;
                line_legend(anno, &s.label, style, legend_len);
            }
        }
        if pending {
            // Nothing visible, but keep the legend entry.
            let anno = chart.draw_series(std::iter::empty::<PathElement<Pt>>()).map_err(backend_err)?;
            any_label = true;
            line_legend(anno, &s.label, style, legend_len);
        }
    }

    // Straight lines (dashed).
    let dash = m.px(8.0) as i32;
    let gap = m.px(5.0) as i32;
    for l in &fig.lines {
        let style = rgb(l.color).stroke_width(m.px(2.0));
        let seg = line_ends(l).and_then(|(a, b)| clip_segment(a, b, &clip));
        let anno = match seg {
            Some((a, b, _, _)) => {
                chart.draw_series(DashedLineSeries::new(vec![a, b], dash, gap, style)).map_err(backend_err)?
            }
            None => chart.draw_series(std::iter::empty::<PathElement<Pt>>()).map_err(backend_err)?,
        };
        if !l.label.trim().is_empty() {
            any_label = true;
            anno.label(l.label.as_str())
                .legend(move |(x, y)| DashedPathElement::new(vec![(x, y), (x + legend_len, y)], dash, gap, style));
        }
    }

    // Markers.
    let radius = m.px(5.0);
    for mk in &fig.markers {
        let fill = rgb(mk.color).filled();
        let outline = BLACK.stroke_width(m.ss);
        let p = (mk.x, mk.y);
        let anno = if usable_pt(p) && clip.contains(p) {
            let element =
                EmptyElement::at(p) + Circle::new((0, 0), radius, fill) + Circle::new((0, 0), radius, outline);
            chart.draw_series(std::iter::once(element)).map_err(backend_err)?
        } else {
            chart.draw_series(std::iter::empty::<PathElement<Pt>>()).map_err(backend_err)?
        };
        if !mk.label.trim().is_empty() {
            any_label = true;
            anno.label(mk.label.as_str()).legend(move |(x, y)| {
                EmptyElement::at((x + legend_len / 2, y))
                    + Circle::new((0, 0), radius, fill)
                    + Circle::new((0, 0), radius, outline)
            });
        }
    }

    if any_label {
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .margin(m.px(10.0))
            .legend_area_size(legend_len + m.px(6.0) as i32)
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(120, 120, 120))
            .label_font(font(m.legend))
            .draw()
            .map_err(backend_err)?;
    }
    Ok(())
}
