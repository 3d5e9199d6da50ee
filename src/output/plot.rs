//! Figure output: line plots (stress–strain curves and the like) and disc
//! plots of particle packings, written as PNG or SVG files.
//!
//! The module depends only on `std` and `plotters`. Text is drawn with the
//! DejaVu Sans font embedded in the binary (`assets/fonts/DejaVuSans.ttf`),
//! registered with plotters' `ab_glyph` font support under the family name
//! `"sans-serif"`, so no system fonts or fontconfig are needed.
//!
//! Files are written atomically: the image goes to a hidden temporary file in
//! the destination folder (same extension), which is then renamed into place.
//!
//! Every function here is meant to be total: bad data (NaN, infinities,
//! mismatched lengths, empty inputs, degenerate ranges) is skipped or
//! repaired instead of causing a panic, and anything unexpected inside
//! plotters is reported as a [`PlotError`].

use std::fmt;
use std::fs;
use std::io::Write;
use std::panic::{self, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use plotters::chart::SeriesAnno;
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters::style::FontStyle;

/// Font family name under which the embedded font is registered.
const FONT_FAMILY: &str = "sans-serif";

/// The embedded DejaVu Sans font (Bitstream Vera licence, see
/// `assets/fonts/LICENSE-DejaVu.txt`).
static DEJAVU_SANS: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

/// Smallest accepted image side in pixels.
const MIN_SIDE: u32 = 64;
/// Largest accepted image side in pixels.
const MAX_SIDE: u32 = 16_384;
/// Largest accepted image area in pixels (64 Mpx, about 192 MB of RGB).
const MAX_PIXELS: u64 = 64 * 1024 * 1024;
/// Values with a larger magnitude are treated like non-finite values.
const VALUE_LIMIT: f64 = 1e300;
/// Relative margin added on each side of automatic axis ranges.
const AUTO_MARGIN: f64 = 0.05;
/// Maximum number of labelled ticks per axis.
const N_X_TICKS: usize = 10;
/// Maximum number of labelled ticks per axis.
const N_Y_TICKS: usize = 10;
/// Maximum number of minor mesh lines between two major ones.
const LIGHT_LINES: usize = 4;
/// Length of the tick marks in output pixels.
const TICK_MARK: u32 = 5;
/// Supersampling factor for PNG output: the image is drawn this many times
/// larger in each direction and averaged down, which anti-aliases lines,
/// circles and text (plotters' bitmap backend draws them aliased).
const SUPERSAMPLE: u32 = 2;

/// Colour of the major mesh lines.
const MESH_BOLD: RGBColor = RGBColor(205, 205, 205);
/// Colour of the minor mesh lines.
const MESH_LIGHT: RGBColor = RGBColor(238, 238, 238);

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

/// A filled disc for [`render_discs`]: centre (x, y), radius r (data units,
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

/// A line segment for [`render_discs`] from (x0, y0) to (x1, y1) (data units),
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

/// Errors of the plotting functions (plotters' errors are wrapped as strings).
#[derive(Debug)]
#[non_exhaustive]
pub enum PlotError {
    /// A file system error while writing, syncing or renaming the output.
    Io(std::io::Error),
    /// An error (or an unexpected panic) inside plotters while drawing or
    /// encoding the image.
    Backend(String),
    /// The embedded font could not be registered with plotters.
    Font(String),
    /// The output path has no extension or one other than `png` / `svg`.
    UnsupportedFormat(String),
    /// The requested image size is outside the accepted limits (each side
    /// 64..=16384 px, at most 64 Mpx in all).
    InvalidSize {
        /// Requested or derived width in pixels.
        width: u32,
        /// Requested or derived height in pixels.
        height: u32,
    },
    /// The output path has no file name.
    InvalidPath(PathBuf),
}

impl fmt::Display for PlotError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            PlotError::Io(e) => write!(f, "plot output i/o error: {e}"),
            PlotError::Backend(msg) => write!(f, "plotting failed: {msg}"),
            PlotError::Font(msg) => write!(f, "font registration failed: {msg}"),
            PlotError::UnsupportedFormat(ext) => {
                write!(f, "unsupported plot file format {ext:?} (use a .png or .svg extension)")
            }
            PlotError::InvalidSize { width, height } => write!(
                f,
                "invalid plot size {width}x{height} px (each side must be {MIN_SIDE}..={MAX_SIDE} px, \
                 at most {MAX_PIXELS} px in all)"
            ),
            PlotError::InvalidPath(p) => write!(f, "invalid plot path {}", p.display()),
        }
    }
}

impl std::error::Error for PlotError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            PlotError::Io(e) => Some(e),
            _ => None,
        }
    }
}

impl From<std::io::Error> for PlotError {
    fn from(e: std::io::Error) -> Self {
        PlotError::Io(e)
    }
}

/// Converts any displayable plotters error into [`PlotError::Backend`].
fn backend_err<E: fmt::Display>(e: E) -> PlotError {
    PlotError::Backend(e.to_string())
}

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
/// atomically as in [`render`].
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

// ---------------------------------------------------------------------------
// Files, fonts, sizes
// ---------------------------------------------------------------------------

/// Output file formats.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Format {
    Png,
    Svg,
}

impl Format {
    fn from_path(path: &Path) -> Result<Self, PlotError> {
        let ext = path.extension().map(|e| e.to_string_lossy().into_owned()).unwrap_or_default();
        match ext.to_ascii_lowercase().as_str() {
            "png" => Ok(Format::Png),
            "svg" => Ok(Format::Svg),
            _ => Err(PlotError::UnsupportedFormat(ext)),
        }
    }

    fn extension(self) -> &'static str {
        match self {
            Format::Png => "png",
            Format::Svg => "svg",
        }
    }
}

fn check_size(width: u32, height: u32) -> Result<(), PlotError> {
    let ok = (MIN_SIDE..=MAX_SIDE).contains(&width)
        && (MIN_SIDE..=MAX_SIDE).contains(&height)
        && u64::from(width) * u64::from(height) <= MAX_PIXELS;
    if ok {
        Ok(())
    } else {
        Err(PlotError::InvalidSize { width, height })
    }
}

/// Registers the embedded font under [`FONT_FAMILY`] once per process.
fn ensure_font() -> Result<(), PlotError> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok =
        *REGISTERED.get_or_init(|| plotters::style::register_font(FONT_FAMILY, FontStyle::Normal, DEJAVU_SANS).is_ok());
    if ok {
        Ok(())
    } else {
        Err(PlotError::Font("the embedded DejaVu Sans font could not be parsed".to_string()))
    }
}

/// Runs `f`, turning a panic into [`PlotError::Backend`].
fn guard<T>(f: impl FnOnce() -> Result<T, PlotError>) -> Result<T, PlotError> {
    match panic::catch_unwind(AssertUnwindSafe(f)) {
        Ok(r) => r,
        Err(payload) => {
            let msg = if let Some(s) = payload.downcast_ref::<&str>() {
                (*s).to_string()
            } else if let Some(s) = payload.downcast_ref::<String>() {
                s.clone()
            } else {
                "unknown panic".to_string()
            };
            Err(PlotError::Backend(format!("panic while drawing: {msg}")))
        }
    }
}

/// Something that can draw itself on any plotters backend.
trait Painter {
    /// Draws on `root`, whose size is the output size times `ss`.
    fn paint<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>, ss: u32) -> Result<(), PlotError>;
}

/// Supersampling factor to use for an output image of `size` pixels.
fn supersample_for(format: Format, size: (u32, u32)) -> u32 {
    let pixels = u64::from(size.0) * u64::from(size.1);
    let ss = u64::from(SUPERSAMPLE);
    if format == Format::Png && pixels * ss * ss <= MAX_PIXELS {
        SUPERSAMPLE
    } else {
        1
    }
}

/// Averages `ss` x `ss` blocks of an RGB image of `w` x `h` pixels.
fn downsample(src: &[u8], w: u32, h: u32, ss: u32) -> Vec<u8> {
    let (ow, oh) = ((w / ss) as usize, (h / ss) as usize);
    let (w, ss) = (w as usize, ss as usize);
    let n = (ss * ss) as u32;
    let mut out = vec![0u8; ow * oh * 3];
    for oy in 0..oh {
        for ox in 0..ow {
            let mut acc = [0u32; 3];
            for dy in 0..ss {
                let row = (oy * ss + dy) * w;
                for dx in 0..ss {
                    let i = (row + ox * ss + dx) * 3;
                    for (a, &v) in acc.iter_mut().zip(&src[i..i + 3]) {
                        *a += u32::from(v);
                    }
                }
            }
            let o = (oy * ow + ox) * 3;
            for (c, a) in out[o..o + 3].iter_mut().zip(acc) {
                *c = ((a + n / 2) / n) as u8;
            }
        }
    }
    out
}

/// Draws with `painter` into a temporary file and renames it onto `path`.
/// `size` is the output size in pixels and `ss` the supersampling factor
/// (PNG only; SVG is always drawn at `ss` = 1).
fn write_atomically<P: Painter>(
    path: &Path,
    format: Format,
    size: (u32, u32),
    ss: u32,
    painter: &P,
) -> Result<(), PlotError> {
    let parent = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    if !parent.is_dir() {
        return Err(PlotError::Io(std::io::Error::new(
            std::io::ErrorKind::NotFound,
            format!("output folder {} does not exist", parent.display()),
        )));
    }
    if path.file_stem().is_none() || path.file_name().is_none() {
        return Err(PlotError::InvalidPath(path.to_path_buf()));
    }
    let tmp = super::temp_path_with_extension(path, format.extension());
    let result = guard(|| {
        match format {
            Format::Png if ss > 1 => {
                let big = (size.0 * ss, size.1 * ss);
                let mut buf = vec![255u8; big.0 as usize * big.1 as usize * 3];
                {
                    let root = BitMapBackend::with_buffer(&mut buf, big).into_drawing_area();
                    painter.paint(&root, ss)?;
                    root.present().map_err(backend_err)?;
                }
                let small = downsample(&buf, big.0, big.1, ss);
                drop(buf);
                let image = BitMapElement::with_owned_buffer((0, 0), size, small)
                    .ok_or_else(|| PlotError::Backend("bitmap size mismatch".to_string()))?;
                let root = BitMapBackend::new(&tmp, size).into_drawing_area();
                root.draw(&image).map_err(backend_err)?;
                root.present().map_err(backend_err)?;
            }
            Format::Png => {
                let root = BitMapBackend::new(&tmp, size).into_drawing_area();
                painter.paint(&root, 1)?;
                root.present().map_err(backend_err)?;
            }
            Format::Svg => {
                let mut svg = String::new();
                {
                    let root = SVGBackend::with_string(&mut svg, size).into_drawing_area();
                    painter.paint(&root, 1)?;
                    root.present().map_err(backend_err)?;
                }
                let mut file = fs::File::create(&tmp)?;
                file.write_all(svg.as_bytes())?;
            }
        }
        // Durable, then visible under `path` (the crate's one atomic commit).
        super::commit_temp(&tmp, path)?;
        Ok(())
    });
    if result.is_err() {
        // The bitmap backend may still have written the file when dropped.
        let _ = fs::remove_file(&tmp);
    }
    result
}

// ---------------------------------------------------------------------------
// Geometry helpers
// ---------------------------------------------------------------------------

type Pt = (f64, f64);

fn usable(v: f64) -> bool {
    v.is_finite() && v.abs() <= VALUE_LIMIT
}

fn usable_pt(p: Pt) -> bool {
    usable(p.0) && usable(p.1)
}

fn rgb(c: (u8, u8, u8)) -> RGBColor {
    RGBColor(c.0, c.1, c.2)
}

/// Axis-aligned rectangle in data coordinates.
#[derive(Debug, Clone, Copy)]
struct Rect {
    x0: f64,
    x1: f64,
    y0: f64,
    y1: f64,
}

impl Rect {
    fn new(x: (f64, f64), y: (f64, f64)) -> Self {
        Rect { x0: x.0, x1: x.1, y0: y.0, y1: y.1 }
    }

    fn contains(&self, p: Pt) -> bool {
        p.0 >= self.x0 && p.0 <= self.x1 && p.1 >= self.y0 && p.1 <= self.y1
    }
}

/// Liang–Barsky clipping of the segment a-b to `r`. Returns the clipped ends
/// and whether each end was moved.
fn clip_segment(a: Pt, b: Pt, r: &Rect) -> Option<(Pt, Pt, bool, bool)> {
    let dx = b.0 - a.0;
    let dy = b.1 - a.1;
    let mut t0 = 0.0f64;
    let mut t1 = 1.0f64;
    for (p, q) in [(-dx, a.0 - r.x0), (dx, r.x1 - a.0), (-dy, a.1 - r.y0), (dy, r.y1 - a.1)] {
        if p == 0.0 {
            if q < 0.0 {
                return None;
            }
        } else {
            let t = q / p;
            if t.is_nan() {
                return None;
            }
            if p < 0.0 {
                if t > t1 {
                    return None;
                }
                if t > t0 {
                    t0 = t;
                }
            } else {
                if t < t0 {
                    return None;
                }
                if t < t1 {
                    t1 = t;
                }
            }
        }
    }
    let pa = if t0 > 0.0 { (a.0 + t0 * dx, a.1 + t0 * dy) } else { a };
    let pb = if t1 < 1.0 { (a.0 + t1 * dx, a.1 + t1 * dy) } else { b };
    Some((pa, pb, t0 > 0.0, t1 < 1.0))
}

/// Clips a polyline to `r`. Non-usable points break the line. Returns the
/// visible runs (a run of one point is an isolated visible sample).
fn clip_polyline(points: impl Iterator<Item = Pt>, r: &Rect) -> Vec<Vec<Pt>> {
    let mut runs = Vec::new();
    let mut cur: Vec<Pt> = Vec::new();
    let mut prev: Option<Pt> = None;
    for p in points {
        if !usable_pt(p) {
            if !cur.is_empty() {
                runs.push(std::mem::take(&mut cur));
            }
            prev = None;
            continue;
        }
        match prev {
            None => {
                if r.contains(p) {
                    cur.push(p);
                }
            }
            Some(q) => match clip_segment(q, p, r) {
                Some((a, b, a_moved, b_moved)) => {
                    if a_moved || cur.is_empty() {
                        if !cur.is_empty() {
                            runs.push(std::mem::take(&mut cur));
                        }
                        cur.push(a);
                    }
                    cur.push(b);
                    if b_moved {
                        runs.push(std::mem::take(&mut cur));
                    }
                }
                None => {
                    if !cur.is_empty() {
                        runs.push(std::mem::take(&mut cur));
                    }
                }
            },
        }
        prev = Some(p);
    }
    if !cur.is_empty() {
        runs.push(cur);
    }
    runs
}

/// Usable sample points of a series (the shorter of x and y wins).
fn series_points<'s>(s: &'s Series<'_>) -> impl Iterator<Item = Pt> + 's {
    s.x.iter().copied().zip(s.y.iter().copied())
}

/// End points of a line, or `None` when any parameter is unusable.
fn line_ends(l: &Line) -> Option<(Pt, Pt)> {
    let (xa, xb) = (l.x0.min(l.x1), l.x0.max(l.x1));
    let a = (xa, l.slope * xa + l.intercept);
    let b = (xb, l.slope * xb + l.intercept);
    if usable(l.slope) && usable(l.intercept) && usable_pt(a) && usable_pt(b) {
        Some((a, b))
    } else {
        None
    }
}

/// Running minimum and maximum.
#[derive(Debug, Clone, Copy)]
struct Bounds {
    lo: f64,
    hi: f64,
}

impl Bounds {
    fn new() -> Self {
        Bounds { lo: f64::INFINITY, hi: f64::NEG_INFINITY }
    }

    fn add(&mut self, v: f64) {
        if usable(v) {
            self.lo = self.lo.min(v);
            self.hi = self.hi.max(v);
        }
    }

    fn get(&self) -> Option<(f64, f64)> {
        (self.lo <= self.hi).then_some((self.lo, self.hi))
    }
}

/// Widens a range that is too small for plotters' tick generation.
fn widen_if_degenerate(lo: f64, hi: f64) -> (f64, f64) {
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
fn auto_range(b: Option<(f64, f64)>) -> (f64, f64) {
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
fn sanitize_fixed(r: Option<(f64, f64)>) -> Option<(f64, f64)> {
    let (a, b) = r?;
    if !usable(a) || !usable(b) {
        return None;
    }
    Some(widen_if_degenerate(a.min(b), a.max(b)))
}

/// The x and y ranges of a figure.
fn figure_ranges(fig: &Figure) -> ((f64, f64), (f64, f64)) {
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

// ---------------------------------------------------------------------------
// Tick labels
// ---------------------------------------------------------------------------

/// Formats tick values of one axis consistently.
#[derive(Debug, Clone)]
struct TickFormat {
    /// Distance between ticks.
    step: f64,
    /// Scientific notation (`1.5e9`) instead of plain decimals.
    sci: bool,
    /// The tick values plotters will label.
    ticks: Vec<f64>,
}

impl TickFormat {
    fn new(range: (f64, f64), n: usize) -> Self {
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

    fn format(&self, v: f64) -> String {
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
    fn max_label_size<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>, style: &TextStyle) -> (u32, u32) {
        self.ticks
            .iter()
            .filter_map(|&t| area.estimate_text_size(&self.format(t), style).ok())
            .fold((0, 0), |(w, h), (tw, th)| (w.max(tw), h.max(th)))
    }
}

/// Text height in pixels of `text` in `style` (0 for empty text).
fn text_height<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, text: &str, style: &TextStyle) -> u32 {
    if text.trim().is_empty() {
        return 0;
    }
    area.estimate_text_size(text, style).map(|(_, h)| h).unwrap_or(0)
}

/// Font sizes and spacings derived from the image size, in drawing pixels
/// (output pixels times the supersampling factor).
#[derive(Debug, Clone, Copy)]
struct Metrics {
    title: f64,
    desc: f64,
    tick: f64,
    legend: f64,
    margin: u32,
    /// Size scale including the supersampling factor.
    scale: f64,
    /// Supersampling factor (drawing pixels per output pixel).
    ss: u32,
}

impl Metrics {
    /// `width` x `height` are drawing pixels, `ss` drawing pixels per output
    /// pixel.
    fn new(width: u32, height: u32, ss: u32) -> Self {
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
    fn px(&self, base: f64) -> u32 {
        (base * self.scale).round().max(1.0) as u32
    }

    /// A width given in output pixels (user line widths), in drawing pixels.
    fn out(&self, px: u32) -> u32 {
        px.clamp(1, 64) * self.ss
    }

    fn tick_mark(&self) -> u32 {
        TICK_MARK * self.ss
    }
}

fn font(size: f64) -> TextStyle<'static> {
    TextStyle::from((FONT_FAMILY, size).into_font()).color(&BLACK)
}

/// Layout of a chart's margins and label areas in pixels.
#[derive(Debug, Clone, Copy)]
struct ChartLayout {
    margin: u32,
    margin_right: u32,
    x_area: u32,
    y_area: u32,
}

impl ChartLayout {
    #[allow(clippy::too_many_arguments)]
    fn compute<DB: DrawingBackend>(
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

// ---------------------------------------------------------------------------
// Line figures
// ---------------------------------------------------------------------------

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

// ---------------------------------------------------------------------------
// Disc figures
// ---------------------------------------------------------------------------

/// Everything needed to draw a disc figure, computed before the image size
/// is known to the backend (the height depends on the data).
struct DiscPainter<'d> {
    title: &'d str,
    discs: &'d [Disc],
    segments: &'d [Segment],
    height: u32,
    title_h: u32,
    metrics: Metrics,
    layout: ChartLayout,
    xr: (f64, f64),
    yr: (f64, f64),
    /// Pixels per data unit (the same in x and y).
    px_per_unit: f64,
}

/// Estimates text sizes without a drawing area (the font must be registered).
fn measure(text: &str, style: &TextStyle) -> (u32, u32) {
    if text.is_empty() {
        return (0, 0);
    }
    style
        .font
        .layout_box(text)
        .map(|((x0, y0), (x1, y1))| ((x1 - x0).max(0) as u32, (y1 - y0).max(0) as u32))
        .unwrap_or((0, 0))
}

impl<'d> DiscPainter<'d> {
    fn new(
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

fn disc_usable(d: &Disc) -> bool {
    usable(d.x) && usable(d.y) && usable(d.r)
}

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

// ---------------------------------------------------------------------------
// Tests
// ---------------------------------------------------------------------------

#[cfg(test)]
mod tests {
    use super::*;

    const PNG_SIGNATURE: [u8; 8] = [0x89, b'P', b'N', b'G', 0x0d, 0x0a, 0x1a, 0x0a];

    fn png_size(bytes: &[u8]) -> (u32, u32) {
        assert!(bytes.len() >= 24, "PNG too short");
        assert_eq!(&bytes[..8], &PNG_SIGNATURE, "not a PNG");
        assert_eq!(&bytes[12..16], b"IHDR");
        let w = u32::from_be_bytes([bytes[16], bytes[17], bytes[18], bytes[19]]);
        let h = u32::from_be_bytes([bytes[20], bytes[21], bytes[22], bytes[23]]);
        (w, h)
    }

    /// Names of all entries of a folder, sorted.
    fn entries(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> =
            fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
        v.sort();
        v
    }

    fn sample_data() -> (Vec<f64>, Vec<f64>) {
        let x: Vec<f64> = (0..=200).map(|i| f64::from(i) * 2.5e-5).collect();
        let y: Vec<f64> = x
            .iter()
            .map(|&e| {
                let peak = 2.5e-3;
                if e <= peak {
                    30e9 * e * (1.0 - 0.4 * e / peak)
                } else {
                    30e9 * peak * 0.6 * (-(e - peak) / 1.5e-3).exp()
                }
            })
            .collect();
        (x, y)
    }

    fn sample_figure<'a>(x: &'a [f64], y: &'a [f64]) -> Figure<'a> {
        let (ip, yp) = y.iter().enumerate().fold((0, f64::MIN), |acc, (i, &v)| if v > acc.1 { (i, v) } else { acc });
        Figure {
            title: "Uniaxial compression: stress-strain".to_string(),
            x_label: "axial strain (-)".to_string(),
            y_label: "axial stress (Pa)".to_string(),
            series: vec![Series { label: "simulation".to_string(), x, y, width: 2, color: (31, 119, 180) }],
            markers: vec![Marker { label: format!("peak {yp:.3e} Pa"), x: x[ip], y: yp, color: (214, 39, 40) }],
            lines: vec![Line {
                label: "E fit = 30 GPa".to_string(),
                slope: 30e9,
                intercept: 0.0,
                x0: 0.0,
                x1: 1.5e-3,
                color: (44, 160, 44),
            }],
            x_range: None,
            y_range: None,
        }
    }

    #[test]
    fn png_has_signature_size_and_no_temp_left() {
        let dir = tempfile::tempdir().unwrap();
        let (x, y) = sample_data();
        let fig = sample_figure(&x, &y);
        let path = dir.path().join("stress_strain.png");
        render(&fig, &path, 900, 600).unwrap();
        let bytes = fs::read(&path).unwrap();
        assert!(!bytes.is_empty());
        assert_eq!(png_size(&bytes), (900, 600));
        assert_eq!(entries(dir.path()), vec!["stress_strain.png".to_string()]);
        // Overwriting an existing file works too.
        render(&fig, &path, 640, 480).unwrap();
        assert_eq!(png_size(&fs::read(&path).unwrap()), (640, 480));
        assert_eq!(entries(dir.path()), vec!["stress_strain.png".to_string()]);
        if let Ok(keep) = std::env::var("PLOT_TEST_KEEP") {
            fs::create_dir_all(&keep).unwrap();
            render(&fig, &Path::new(&keep).join("figure.png"), 1200, 800).unwrap();
        }
    }

    #[test]
    fn svg_contains_svg_tag_and_title() {
        let dir = tempfile::tempdir().unwrap();
        let (x, y) = sample_data();
        let fig = sample_figure(&x, &y);
        let path = dir.path().join("curve.SVG");
        render(&fig, &path, 800, 500).unwrap();
        let text = fs::read_to_string(&path).unwrap();
        assert!(!text.is_empty());
        assert!(text.contains("<svg"));
        assert!(text.contains("Uniaxial compression: stress-strain"));
        assert!(text.contains("sans-serif"));
        assert_eq!(entries(dir.path()), vec!["curve.SVG".to_string()]);
    }

    #[test]
    fn discs_png_and_svg() {
        let dir = tempfile::tempdir().unwrap();
        let mut discs = Vec::new();
        for i in 0..20 {
            for j in 0..30 {
                let r = 0.45e-3 + 0.05e-3 * f64::from((i * 7 + j * 3) % 5) / 4.0;
                discs.push(Disc {
                    x: f64::from(i) * 1e-3 + if j % 2 == 0 { 0.0 } else { 0.5e-3 },
                    y: f64::from(j) * 0.87e-3,
                    r,
                    fill: if (i + j) % 7 == 0 { (230, 160, 60) } else { (170, 190, 215) },
                });
            }
        }
        let segments = vec![
            Segment { x0: 2e-3, y0: 3e-3, x1: 3e-3, y1: 3e-3, color: (200, 0, 0), width: 3 },
            Segment { x0: 10e-3, y0: 15e-3, x1: 10.5e-3, y1: 15.87e-3, color: (200, 0, 0), width: 3 },
        ];
        let png = dir.path().join("packing.png");
        render_discs("Packing, broken bonds in red", &discs, &segments, &png, 500).unwrap();
        let bytes = fs::read(&png).unwrap();
        let (w, h) = png_size(&bytes);
        assert_eq!(w, 500);
        assert!(h > 500, "tall sample must give a tall image, got {h}");
        let svg = dir.path().join("packing.svg");
        render_discs("Packing", &discs, &segments, &svg, 500).unwrap();
        assert!(fs::read_to_string(&svg).unwrap().contains("<svg"));
        assert_eq!(entries(dir.path()), vec!["packing.png".to_string(), "packing.svg".to_string()]);
        if let Ok(keep) = std::env::var("PLOT_TEST_KEEP") {
            fs::create_dir_all(&keep).unwrap();
            render_discs("Packing, broken bonds in red", &discs, &segments, &Path::new(&keep).join("discs.png"), 600)
                .unwrap();
        }
    }

    #[test]
    fn disc_aspect_is_equal() {
        ensure_font().unwrap();
        let discs =
            [Disc { x: 0.0, y: 0.0, r: 1.0, fill: (0, 0, 0) }, Disc { x: 9.0, y: 3.0, r: 1.0, fill: (0, 0, 0) }];
        for ss in [1, 2, 3] {
            let p = DiscPainter::new("t", &discs, &[], 800, ss).unwrap();
            assert_eq!(p.height % ss, 0);
            let pw = 800 * ss - p.layout.margin - p.layout.margin_right - p.layout.y_area;
            let ph = p.height - p.title_h - 2 * p.layout.margin - p.layout.x_area;
            let sx = f64::from(pw - 1) / (p.xr.1 - p.xr.0);
            let sy = f64::from(ph - 1) / (p.yr.1 - p.yr.0);
            assert!((sx / sy - 1.0).abs() < 1e-9, "sx {sx} sy {sy}");
            assert!((sx - p.px_per_unit).abs() < 1e-9 * sx);
            assert!(p.xr.0 <= -1.0 && p.xr.1 >= 10.0);
            assert!(p.yr.0 <= -1.0 && p.yr.1 >= 4.0);
        }
    }

    #[test]
    fn empty_and_nan_inputs_do_not_panic() {
        let dir = tempfile::tempdir().unwrap();
        // Completely empty figure.
        let empty = Figure::default();
        let p = dir.path().join("empty.png");
        render(&empty, &p, 300, 200).unwrap();
        assert_eq!(png_size(&fs::read(&p).unwrap()), (300, 200));
        assert_eq!(figure_ranges(&empty), ((0.0, 1.0), (0.0, 1.0)));

        // Empty, NaN, infinite, mismatched and constant series.
        let nan = [f64::NAN; 5];
        let xs = [0.0, 1.0, f64::NAN, 3.0, f64::INFINITY, 5.0, 6.0];
        let ys = [1.0, f64::NAN, 2.0, 3.0, 4.0, -f64::INFINITY, 1e301];
        let cx = [2.0; 4];
        let cy = [7.0; 3];
        let one = [1.5];
        let fig = Figure {
            title: "NaN & <odd> \"text\"".to_string(),
            x_label: String::new(),
            y_label: "y".to_string(),
            series: vec![
                Series { label: "empty".to_string(), x: &[], y: &[], width: 0, color: (0, 0, 0) },
                Series { label: "nan".to_string(), x: &nan, y: &nan, width: 1, color: (255, 0, 0) },
                Series { label: String::new(), x: &xs, y: &ys, width: 1000, color: (0, 255, 0) },
                Series { label: "constant".to_string(), x: &cx, y: &cy, width: 2, color: (0, 0, 255) },
                Series { label: "single".to_string(), x: &one, y: &one, width: 2, color: (0, 128, 255) },
            ],
            markers: vec![Marker { label: "nan marker".to_string(), x: f64::NAN, y: 1.0, color: (1, 2, 3) }],
            lines: vec![Line {
                label: "bad line".to_string(),
                slope: f64::INFINITY,
                intercept: 0.0,
                x0: 0.0,
                x1: 1.0,
                color: (9, 9, 9),
            }],
            x_range: None,
            y_range: None,
        };
        render(&fig, &dir.path().join("nan.png"), 400, 300).unwrap();
        render(&fig, &dir.path().join("nan.svg"), 400, 300).unwrap();

        // Only NaN data: still axes 0..1.
        let only_nan = Figure {
            series: vec![Series { label: String::new(), x: &nan, y: &nan, width: 1, color: (0, 0, 0) }],
            ..Figure::default()
        };
        assert_eq!(figure_ranges(&only_nan), ((0.0, 1.0), (0.0, 1.0)));
        render(&only_nan, &dir.path().join("only_nan.png"), 200, 200).unwrap();

        // Odd fixed ranges: reversed, zero-size, NaN, tiny relative span, huge.
        for (xr, yr) in [
            (Some((1.0, 0.0)), Some((5.0, 5.0))),
            (Some((f64::NAN, 1.0)), Some((0.0, 0.0))),
            (Some((1e9, 1e9 + 1e-7)), Some((-1e300, 1e300))),
            (Some((1e-30, 2e-30)), Some((0.5, 0.5000001))),
        ] {
            let f = Figure { x_range: xr, y_range: yr, ..fig.clone() };
            render(&f, &dir.path().join("ranges.png"), 320, 240).unwrap();
        }

        // Discs: nothing, NaN, zero radius, a single point.
        let d = dir.path().join("d.png");
        render_discs("", &[], &[], &d, 300).unwrap();
        let odd = [
            Disc { x: f64::NAN, y: 0.0, r: 1.0, fill: (0, 0, 0) },
            Disc { x: 1.0, y: 1.0, r: 0.0, fill: (0, 0, 0) },
            Disc { x: 2.0, y: 1.0, r: -0.5, fill: (0, 0, 0) },
        ];
        let segs = [Segment { x0: 0.0, y0: f64::INFINITY, x1: 1.0, y1: 1.0, color: (0, 0, 0), width: 0 }];
        render_discs("odd", &odd, &segs, &d, 300).unwrap();
        render_discs("one", &odd[1..2], &[], &d, 300).unwrap();
        // A very flat and a very tall sample.
        let flat =
            [Disc { x: 0.0, y: 0.0, r: 0.01, fill: (0, 0, 0) }, Disc { x: 100.0, y: 0.0, r: 0.01, fill: (0, 0, 0) }];
        render_discs("flat", &flat, &[], &d, 400).unwrap();
        let tall: Vec<Disc> = flat.iter().map(|d| Disc { x: d.y, y: d.x, ..*d }).collect();
        render_discs("tall", &tall, &[], &d, 400).unwrap();
        let (w, h) = png_size(&fs::read(&d).unwrap());
        assert_eq!((w, h), (400, 1600));
    }

    #[test]
    fn bad_requests_are_errors() {
        let dir = tempfile::tempdir().unwrap();
        let fig = Figure::default();
        assert!(matches!(render(&fig, &dir.path().join("a.jpg"), 300, 200), Err(PlotError::UnsupportedFormat(_))));
        assert!(matches!(render(&fig, &dir.path().join("noext"), 300, 200), Err(PlotError::UnsupportedFormat(_))));
        assert!(matches!(render(&fig, &dir.path().join("a.png"), 0, 200), Err(PlotError::InvalidSize { .. })));
        assert!(matches!(render(&fig, &dir.path().join("missing/a.png"), 300, 200), Err(PlotError::Io(_))));
        assert!(matches!(
            render_discs("", &[], &[], &dir.path().join("a.png"), 10),
            Err(PlotError::InvalidSize { .. })
        ));
        let e = render(&fig, &dir.path().join("a.gif"), 300, 200).unwrap_err();
        assert!(e.to_string().contains("gif"));
        assert!(entries(dir.path()).is_empty());
    }

    #[test]
    fn tick_labels_are_short() {
        let f = TickFormat::new((0.0, 2.0e9), 10);
        assert_eq!(f.format(1.5e9), "1.5e9");
        assert_eq!(f.format(2.0e9), "2e9");
        assert_eq!(f.format(0.0), "0");
        assert_eq!(f.format(1e-7), "0");
        let f = TickFormat::new((0.0, 1.0), 10);
        assert_eq!(f.format(0.5), "0.5");
        let f = TickFormat::new((0.0, 5e-3), 10);
        assert_eq!(f.format(2e-3), "0.002");
        let f = TickFormat::new((0.0, 5e-4), 10);
        assert_eq!(f.format(2e-4), "2e-4");
        // Labels of the actual ticks are distinct and short for many ranges.
        for r in [
            (0.0, 1.2e-4),
            (-3.3e9, 7.1e9),
            (0.0, 0.0123),
            (1.0e9, 1.0e9 + 3.0e3),
            (-1.0, 1.0),
            (12.0, 13.0),
            (0.0, 4.4e7),
        ] {
            let f = TickFormat::new(r, 10);
            let labels: Vec<String> = f.ticks.iter().map(|&t| f.format(t)).collect();
            let mut unique = labels.clone();
            unique.sort();
            unique.dedup();
            assert_eq!(unique.len(), labels.len(), "{r:?}: {labels:?}");
            assert!(labels.iter().all(|l| l.len() <= 12), "{r:?}: {labels:?}");
        }
        let f = TickFormat::new((-1.0e9, 1.0e9), 10);
        assert_eq!(f.format(-5e8), "-5e8");
        let f = TickFormat::new((0.0, 250.0), 10);
        assert_eq!(f.format(150.0), "150");
    }

    #[test]
    fn clipping() {
        let r = Rect::new((0.0, 1.0), (0.0, 1.0));
        let runs = clip_polyline([(-1.0, 0.5), (0.5, 0.5), (2.0, 0.5), (0.5, 0.25), (0.5, 0.75)].into_iter(), &r);
        assert_eq!(runs.len(), 2);
        let expect = [(0.0, 0.5), (0.5, 0.5), (1.0, 0.5)];
        assert_eq!(runs[0].len(), 3);
        for (p, q) in runs[0].iter().zip(expect) {
            assert!((p.0 - q.0).abs() < 1e-12 && (p.1 - q.1).abs() < 1e-12);
        }
        assert_eq!(runs[1].len(), 3);
        assert!(clip_segment((2.0, 2.0), (3.0, 3.0), &r).is_none());
    }
}
