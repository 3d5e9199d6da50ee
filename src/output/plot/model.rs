//! The figures' data: what a caller hands to [`render`](super::render) and
//! [`render_discs`](super::render_discs), plain values with no drawing in them.

/// One curve: x and y samples (same length), a label for the legend, line
/// width in px, RGB colour.
///
/// If `x` and `y` differ in length the extra samples of the longer one are
/// ignored. Samples where x or y is not finite break the curve (a gap is
/// drawn). An empty `label` keeps the curve out of the legend. A `width` of
/// 0 is drawn as 1 px.
#[derive(Debug, Clone, PartialEq)]
pub struct Series<'a> {
    /// Legend text; empty for no legend entry.
    pub label: String,
    /// Abscissae of the samples.
    pub x: &'a [f64],
    /// Ordinates of the samples.
    pub y: &'a [f64],
    /// Line width in pixels.
    pub width: u32,
    /// Line colour as (red, green, blue).
    pub color: (u8, u8, u8),
}

/// A marker point (e.g. the peak) with a legend label.
///
/// Drawn as a filled circle with a thin black outline. Non-finite markers are
/// skipped.
#[derive(Debug, Clone, PartialEq)]
pub struct Marker {
    /// Legend text; empty for no legend entry.
    pub label: String,
    /// Abscissa of the marker.
    pub x: f64,
    /// Ordinate of the marker.
    pub y: f64,
    /// Fill colour as (red, green, blue).
    pub color: (u8, u8, u8),
}

/// A straight line y = slope*x + intercept drawn between x0 and x1 (e.g. the
/// fitted Young's modulus line).
///
/// Drawn dashed, 2 px wide (scaled with the image size). `x0 > x1` is
/// accepted; non-finite parameters skip the line.
#[derive(Debug, Clone, PartialEq)]
pub struct Line {
    /// Legend text; empty for no legend entry.
    pub label: String,
    /// Slope of the line (y units per x unit).
    pub slope: f64,
    /// Value of y at x = 0.
    pub intercept: f64,
    /// One end of the drawn part (x coordinate).
    pub x0: f64,
    /// The other end of the drawn part (x coordinate).
    pub x1: f64,
    /// Line colour as (red, green, blue).
    pub color: (u8, u8, u8),
}

/// A whole figure: title, axis labels, series, markers, lines, optional fixed
/// axis ranges.
///
/// With `x_range`/`y_range` set to `None` the range is taken from the data
/// (series, markers and lines) plus a 5 % margin on each side; with only one
/// of them fixed, the automatic one is computed from the data that is visible
/// inside the fixed one. A fixed range given in reverse order is sorted, a
/// zero-size one is widened and a non-finite one is ignored (automatic
/// range). A figure without any usable data gets the range 0..1. Everything
/// is clipped to the plotting area.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Figure<'a> {
    /// Title drawn above the plot; empty for none.
    pub title: String,
    /// Label of the horizontal axis; empty for none.
    pub x_label: String,
    /// Label of the vertical axis; empty for none.
    pub y_label: String,
    /// Curves, drawn in order (later ones on top).
    pub series: Vec<Series<'a>>,
    /// Marker points, drawn above the curves and lines.
    pub markers: Vec<Marker>,
    /// Straight lines, drawn above the curves.
    pub lines: Vec<Line>,
    /// Fixed x axis range (min, max), or `None` for automatic.
    pub x_range: Option<(f64, f64)>,
    /// Fixed y axis range (min, max), or `None` for automatic.
    pub y_range: Option<(f64, f64)>,
}

/// A filled disc for [`super::render_discs`]: centre (x, y), radius r (data units,
/// e.g. metres) and fill colour.
///
/// Discs with a non-finite centre or radius are skipped; a negative radius is
/// used by magnitude. Discs of at least 4 px radius get a thin darker outline.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Disc {
    /// Centre abscissa.
    pub x: f64,
    /// Centre ordinate.
    pub y: f64,
    /// Radius.
    pub r: f64,
    /// Fill colour as (red, green, blue).
    pub fill: (u8, u8, u8),
}

/// A line segment for [`super::render_discs`] from (x0, y0) to (x1, y1) (data units),
/// with colour and width in px, e.g. a broken bond. Drawn above the discs.
/// Segments with a non-finite end are skipped.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Segment {
    /// Start abscissa.
    pub x0: f64,
    /// Start ordinate.
    pub y0: f64,
    /// End abscissa.
    pub x1: f64,
    /// End ordinate.
    pub y1: f64,
    /// Line colour as (red, green, blue).
    pub color: (u8, u8, u8),
    /// Line width in pixels (0 is drawn as 1 px).
    pub width: u32,
}
