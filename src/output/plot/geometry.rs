//! Geometry in data coordinates: usable values, clipping of segments and
//! polylines to a rectangle, running bounds, the points of series and lines.

use plotters::prelude::RGBColor;

use super::model::{Line, Series};

/// Values with a larger magnitude are treated like non-finite values.
const VALUE_LIMIT: f64 = 1e300;

/// A point (x, y) in data coordinates.
pub(super) type Pt = (f64, f64);

/// Whether `v` is finite and at most [`VALUE_LIMIT`] in magnitude.
pub(super) fn usable(v: f64) -> bool {
    v.is_finite() && v.abs() <= VALUE_LIMIT
}

/// Whether both coordinates of `p` are [`usable`].
pub(super) fn usable_pt(p: Pt) -> bool {
    usable(p.0) && usable(p.1)
}

/// A plotters colour from (red, green, blue).
pub(super) fn rgb(c: (u8, u8, u8)) -> RGBColor {
    RGBColor(c.0, c.1, c.2)
}

/// Axis-aligned rectangle in data coordinates.
#[derive(Debug, Clone, Copy)]
pub(super) struct Rect {
    x0: f64,
    x1: f64,
    y0: f64,
    y1: f64,
}

impl Rect {
    /// The rectangle x.0..=x.1 by y.0..=y.1.
    pub(super) fn new(x: (f64, f64), y: (f64, f64)) -> Self {
        Rect { x0: x.0, x1: x.1, y0: y.0, y1: y.1 }
    }

    /// Whether `p` lies inside or on the border.
    pub(super) fn contains(&self, p: Pt) -> bool {
        p.0 >= self.x0 && p.0 <= self.x1 && p.1 >= self.y0 && p.1 <= self.y1
    }
}

/// Liang–Barsky clipping of the segment a-b to `r`. Returns the clipped ends
/// and whether each end was moved.
pub(super) fn clip_segment(a: Pt, b: Pt, r: &Rect) -> Option<(Pt, Pt, bool, bool)> {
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
pub(super) fn clip_polyline(points: impl Iterator<Item = Pt>, r: &Rect) -> Vec<Vec<Pt>> {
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
pub(super) fn series_points<'s>(s: &'s Series<'_>) -> impl Iterator<Item = Pt> + 's {
    s.x.iter().copied().zip(s.y.iter().copied())
}

/// End points of a line, or `None` when any parameter is unusable.
pub(super) fn line_ends(l: &Line) -> Option<(Pt, Pt)> {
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
pub(super) struct Bounds {
    lo: f64,
    hi: f64,
}

impl Bounds {
    /// Empty bounds.
    pub(super) fn new() -> Self {
        Bounds { lo: f64::INFINITY, hi: f64::NEG_INFINITY }
    }

    /// Includes `v` if it is [`usable`].
    pub(super) fn add(&mut self, v: f64) {
        if usable(v) {
            self.lo = self.lo.min(v);
            self.hi = self.hi.max(v);
        }
    }

    /// (min, max), or `None` when nothing usable was added.
    pub(super) fn get(&self) -> Option<(f64, f64)> {
        (self.lo <= self.hi).then_some((self.lo, self.hi))
    }
}
