//! Sequential "drop and roll" deposition of discs: a purely geometric packing.
//!
//! Settling N polydisperse discs under gravity with the dynamic solver would take of the
//! order of 1e7 time steps. This module builds a dense, mechanically stable starting
//! packing without any dynamics, with the classic random sequential deposition with
//! rolling (Visscher and Bolsterli, 1972):
//!
//! 1. each disc is dropped vertically from above the pile at a random x;
//! 2. it stops at the first support it meets (a disc already in place, a fixed obstacle
//!    disc, or the floor plane);
//! 3. resting on a single disc j, it rolls downhill around j (its centre stays at distance
//!    R + R_j from the centre of j) until it touches a second support: another disc, a
//!    side plane or the floor. If it reaches the equator of j (level with the centre of j)
//!    without touching anything it falls vertically again from there;
//! 4. it is stable when the x of its centre lies between the x of the two contact points
//!    (the floor is always stable, and so is a side plane together with a disc on the
//!    other side); otherwise it rolls on the new, lower support in the same direction.
//!
//! The motion is frictionless and quasi-static, so a disc never rolls past the equator of
//! its support: a small disc rolling off a large disc that lies on the floor falls at the
//! equator and ends at a horizontal distance R + R_j from it, not in the wedge under it.
//! A disc may also come to rest wedged between a disc below it and a disc that overhangs
//! it; that position is in equilibrium too (the weight lies in the cone of the two contact
//! normals).
//!
//! The result depends only on the inputs and on the random generator's state, bit for bit.
//! A uniform bucket grid ([`BucketGrid`], cell side at least twice the largest radius)
//! keeps every query local, so thousands of discs deposit in milliseconds.
//!
//! All lengths are in metres.

use crate::physics::math::{Real, Vec2};
use crate::physics::neighbor::BucketGrid;
use rand::Rng;
use std::f64::consts::{FRAC_PI_2, PI};

/// A fixed disc that deposited particles can rest on (a wall particle): centre and radius, m.
#[derive(Clone, Copy, Debug)]
pub struct Disc {
    /// Centre of the disc, m.
    pub centre: Vec2,
    /// Radius of the disc, m (finite and > 0).
    pub radius: Real,
}

/// Why a deposition failed.
#[derive(Debug, Clone, PartialEq)]
pub enum DepositionError {
    /// The inputs cannot be used (non-positive or non-finite radius, box too narrow for the
    /// largest disc, non-finite box, ...); the message says which input and why.
    InvalidInput(String),
    /// Particle `particle` (index into the radii) came to rest with its top `y_top` (m)
    /// above the ceiling `ceiling` (m): the box is too small for the pile.
    AboveCeiling {
        /// Index of the offending disc in the radii slice.
        particle: usize,
        /// y of the top of that disc at rest (centre y + R), m.
        y_top: Real,
        /// The ceiling of the box, m.
        ceiling: Real,
    },
    /// Particle `particle` did not reach a stable rest: its fall-and-roll sequence took
    /// more than the step cap, or its height would have increased (a numerical breakdown
    /// of the geometry, e.g. obstacles that already overlap).
    NoStableRest {
        /// Index of the offending disc in the radii slice.
        particle: usize,
        /// Fall and roll steps taken before giving up.
        steps: usize,
    },
}

impl std::fmt::Display for DepositionError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            DepositionError::InvalidInput(msg) => write!(f, "invalid deposition input: {msg}"),
            DepositionError::AboveCeiling { particle, y_top, ceiling } => write!(
                f,
                "deposited disc {particle} rests with its top at y = {y_top:e} m, above the \
                 ceiling y = {ceiling:e} m (box too small)"
            ),
            DepositionError::NoStableRest { particle, steps } => {
                write!(f, "deposited disc {particle} found no stable rest after {steps} fall/roll steps")
            }
        }
    }
}

impl std::error::Error for DepositionError {}

/// Parameters of the deposition: the box the discs are packed in, m.
///
/// The vertical lines x = `x_min` and x = `x_max` and the horizontal line y = `y_floor`
/// are hard planes; `y_ceiling` is only a check (no disc top may end above it).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DepositionBox {
    /// x of the left side plane, m.
    pub x_min: Real,
    /// x of the right side plane, m (> `x_min` + twice the largest radius).
    pub x_max: Real,
    /// y of the floor plane, m.
    pub y_floor: Real,
    /// Highest allowed y of the top of a deposited disc, m (> `y_floor`).
    pub y_ceiling: Real,
}

/// Places discs of the given radii one after another (in the order given), returns their centres.
/// `obstacles` are fixed discs (bottom and side wall particles); additionally the vertical lines
/// x = x_min, x = x_max and the horizontal line y = y_floor are hard planes a disc may rest against
/// or on. Initial x of each drop is uniform in [x_min + R, x_max - R] drawn from `rng`.
/// A disc whose final top (y + R) exceeds y_ceiling is an error (box too small).
///
/// Radii are in m, centres come back in m, in the order of `radii`. Every disc touches its
/// supports up to rounding and overlaps nothing by more than 1e-9 R. Besides one draw per
/// disc for the drop x, `rng` gives one boolean whenever a disc lands exactly on top of
/// another (to choose the side it rolls to). The same inputs and the same `rng` state give
/// bitwise identical centres.
///
/// # Errors
/// [`DepositionError::InvalidInput`] for unusable inputs (checked before anything is placed),
/// [`DepositionError::AboveCeiling`] when the box is too small,
/// [`DepositionError::NoStableRest`] when the geometry breaks down (e.g. overlapping obstacles).
pub fn deposit<R: rand::Rng>(
    radii: &[Real],
    obstacles: &[Disc],
    bx: &DepositionBox,
    rng: &mut R,
) -> Result<Vec<Vec2>, DepositionError> {
    let mut source = RngSource { rng };
    run(radii, obstacles, bx, &mut source)
}

/// Most fall and roll steps one disc may take before [`DepositionError::NoStableRest`].
const MAX_STEPS: usize = 10_000;
/// Angular window (rad) within which a contact just behind the current position counts as
/// an immediate contact (rounding of an exact touch).
const ANGLE_EPS: Real = 1e-10;
/// Height tolerance, relative to R: a support whose contact height is at most this much
/// above the current height is still below; heights may rise by at most this much per step.
const Y_TOL: Real = 1e-9;
/// A disc support that is less than this much (relative to R) above the floor support
/// loses to the floor.
const FLOOR_TIE: Real = 1e-12;
/// Discs met within about 1e-6 rad of their equator while falling are passed (a horizontal
/// contact normal cannot support): threshold on (R+R_k)^2 - dx^2, relative to (R+R_k)^2.
const GRAZE: Real = 1e-12;
/// Overlaps larger than this (relative to R) are removed by nudging the disc upwards.
const NUDGE_TOL: Real = 1e-12;

/// Where the drop x and the tie-breaking coin come from.
trait DropSource {
    /// Drop x, uniform in [lo, hi].
    fn drop_x(&mut self, lo: Real, hi: Real) -> Real;
    /// Side choice for a disc that lands exactly on top of another: true means +x.
    fn coin(&mut self) -> bool;
}

/// The public source: a random generator.
struct RngSource<'a, R: Rng> {
    rng: &'a mut R,
}

impl<R: Rng> DropSource for RngSource<'_, R> {
    fn drop_x(&mut self, lo: Real, hi: Real) -> Real {
        self.rng.gen_range(lo..=hi)
    }
    fn coin(&mut self) -> bool {
        self.rng.gen::<bool>()
    }
}

/// Checks the inputs, returns the largest radius over discs and obstacles.
fn validate(radii: &[Real], obstacles: &[Disc], bx: &DepositionBox) -> Result<Real, DepositionError> {
    let bad = |m: String| Err(DepositionError::InvalidInput(m));
    let fields = [("x_min", bx.x_min), ("x_max", bx.x_max), ("y_floor", bx.y_floor), ("y_ceiling", bx.y_ceiling)];
    for (name, v) in fields {
        if !v.is_finite() {
            return bad(format!("box {name} = {v} is not finite"));
        }
    }
    let width = bx.x_max - bx.x_min;
    if !(width.is_finite() && width > 0.0) {
        return bad(format!("box width x_max - x_min = {width} must be finite and > 0"));
    }
    let height = bx.y_ceiling - bx.y_floor;
    if !(height.is_finite() && height > 0.0) {
        return bad(format!("box height y_ceiling - y_floor = {height} must be finite and > 0"));
    }
    if radii.len() + obstacles.len() > u32::MAX as usize {
        return bad(format!("too many discs ({} + {} obstacles)", radii.len(), obstacles.len()));
    }
    let mut rmax_free: Real = 0.0;
    for (i, &r) in radii.iter().enumerate() {
        if !(r.is_finite() && r > 0.0) {
            return bad(format!("radius {i} = {r} must be finite and > 0"));
        }
        rmax_free = rmax_free.max(r);
    }
    let mut rmax = rmax_free;
    for (i, o) in obstacles.iter().enumerate() {
        if !(o.radius.is_finite() && o.radius > 0.0) {
            return bad(format!("obstacle {i} radius = {} must be finite and > 0", o.radius));
        }
        if !o.centre.is_finite() {
            return bad(format!("obstacle {i} centre {:?} is not finite", o.centre));
        }
        rmax = rmax.max(o.radius);
    }
    if width <= 2.0 * rmax_free {
        return bad(format!("box width {width:e} m must exceed the largest diameter {:e} m", 2.0 * rmax_free));
    }
    Ok(rmax)
}

/// Validates, then deposits every disc with drops from `src`.
fn run(
    radii: &[Real],
    obstacles: &[Disc],
    bx: &DepositionBox,
    src: &mut dyn DropSource,
) -> Result<Vec<Vec2>, DepositionError> {
    let rmax = validate(radii, obstacles, bx)?;
    let mut out = Vec::with_capacity(radii.len());
    if radii.is_empty() {
        return Ok(out);
    }
    let mut packer = Packer::new(radii, obstacles, bx, rmax);
    for (i, &r) in radii.iter().enumerate() {
        let x = src.drop_x(bx.x_min + r, bx.x_max - r);
        let p = packer.place(i, r, x, src)?;
        if p.y + r > bx.y_ceiling {
            return Err(DepositionError::AboveCeiling { particle: i, y_top: p.y + r, ceiling: bx.y_ceiling });
        }
        packer.add(p, r);
        out.push(p);
    }
    Ok(out)
}

/// How a roll around a support ended.
enum RollEnd {
    /// Reached the equator of the support without touching anything: falls from there.
    Equator,
    /// Touched the floor or a side plane: stable.
    Plane,
    /// Touched another disc (index).
    Disc(usize),
}

/// The discs in place (obstacles first, then the deposited ones) and their grid.
struct Packer<'a> {
    bx: &'a DepositionBox,
    pos: Vec<Vec2>,
    rad: Vec<Real>,
    /// Largest radius over discs and obstacles, m.
    rmax: Real,
    grid: BucketGrid,
}

impl<'a> Packer<'a> {
    fn new(radii: &[Real], obstacles: &[Disc], bx: &'a DepositionBox, rmax: Real) -> Packer<'a> {
        let h = 2.0 * rmax;
        // The highest a deposited centre can get: on top of the highest obstacle or the
        // floor, plus every diameter; no need to go above the ceiling.
        let base = obstacles.iter().map(|o| o.centre.y + o.radius).fold(bx.y_floor, Real::max);
        let pile: Real = radii.iter().map(|r| 2.0 * r).sum();
        let top = (base + pile).min(bx.y_ceiling);
        let top = if top.is_finite() { top } else { bx.y_ceiling };
        let grid = BucketGrid::new(
            Vec2::new(bx.x_min - h, bx.y_floor - h),
            Vec2::new(bx.x_max + h, top.max(bx.y_floor) + h),
            h,
            radii.len() + obstacles.len(),
        );
        let n = radii.len() + obstacles.len();
        let mut packer = Packer { bx, pos: Vec::with_capacity(n), rad: Vec::with_capacity(n), rmax, grid };
        for o in obstacles {
            packer.add(o.centre, o.radius);
        }
        packer
    }

    fn add(&mut self, p: Vec2, r: Real) {
        let id = self.pos.len() as u32;
        self.pos.push(p);
        self.rad.push(r);
        self.grid.insert(id, p);
    }

    /// Drops disc `particle` of radius `r` at x = `x_drop` and lets it fall and roll to rest.
    fn place(&self, particle: usize, r: Real, x_drop: Real, src: &mut dyn DropSource) -> Result<Vec2, DepositionError> {
        let tol = Y_TOL * r;
        let mut p = Vec2::new(x_drop, Real::INFINITY);
        let mut exclude: Option<usize> = None;
        let mut steps = 0usize;
        let fail = |steps| DepositionError::NoStableRest { particle, steps };
        loop {
            steps += 1;
            if steps > MAX_STEPS {
                return Err(fail(steps));
            }
            let (y, support) = self.fall(p.x, p.y, r, exclude);
            if y.is_nan() || y > p.y + tol {
                return Err(fail(steps));
            }
            p.y = y;
            let Some(first) = support else {
                return Ok(self.settle(p, r));
            };
            let dx = p.x - self.pos[first].x;
            let dir: Real = if dx > 0.0 {
                1.0
            } else if dx < 0.0 {
                -1.0
            } else if src.coin() {
                1.0
            } else {
                -1.0
            };
            let mut on = first;
            loop {
                steps += 1;
                if steps > MAX_STEPS {
                    return Err(fail(steps));
                }
                let (end, q) = self.roll(p, on, dir, r);
                if !q.is_finite() || q.y > p.y + tol {
                    return Err(fail(steps));
                }
                p = q;
                match end {
                    RollEnd::Equator => {
                        exclude = Some(on);
                        break;
                    }
                    RollEnd::Plane => return Ok(self.settle(p, r)),
                    RollEnd::Disc(k) => {
                        if self.stable(p, r, on, k) {
                            return Ok(self.settle(p, r));
                        }
                        on = k;
                    }
                }
            }
        }
    }

    /// Falls vertically at `x` from centre height `y_from` (may be +inf). Returns the
    /// landing centre height and the disc landed on (None: the floor).
    fn fall(&self, x: Real, y_from: Real, r: Real, exclude: Option<usize>) -> (Real, Option<usize>) {
        let floor_y = self.bx.y_floor + r;
        let reach = r + self.rmax;
        let g = &self.grid;
        let (c0, c1) = (g.col(x - reach), g.col(x + reach));
        let occupied = g.column_top(c0, c1);
        if occupied == 0 {
            return (floor_y, None);
        }
        let lim = y_from + Y_TOL * r;
        let mut start = occupied - 1;
        if lim.is_finite() {
            start = start.min(g.row(lim));
        }
        let mut best_y = Real::NEG_INFINITY;
        let mut best_k: Option<usize> = None;
        for row in (0..=start).rev() {
            // Rows from the top down: none below can hold a higher support.
            if g.row_y_max(row) + reach < best_y.max(floor_y) {
                break;
            }
            g.visit_cells(c0..=c1, row..=row, |k| {
                if Some(k) == exclude {
                    return;
                }
                let q = self.pos[k];
                let m = r + self.rad[k];
                let dx = x - q.x;
                let s2 = m * m - dx * dx;
                if s2 <= GRAZE * m * m {
                    return;
                }
                let top = q.y + s2.sqrt();
                if top > lim {
                    return;
                }
                if top > best_y {
                    best_y = top;
                    best_k = Some(k);
                }
            });
        }
        match best_k {
            Some(k) if best_y > floor_y + FLOOR_TIE * r => (best_y, Some(k)),
            _ => (floor_y, None),
        }
    }

    /// Rolls the disc of radius `r` at `p` around support `on`, in direction `dir` (+1: +x),
    /// downhill to the first contact or to the equator. Returns how it ended and where.
    fn roll(&self, p: Vec2, on: usize, dir: Real, r: Real) -> (RollEnd, Vec2) {
        let c = self.pos[on];
        let l = r + self.rad[on];
        let rel = p - c;
        // Angle from the vertical through the centre of `on`, growing in the roll direction.
        let th0 = (dir * rel.x).atan2(rel.y).max(0.0);
        if th0 >= FRAC_PI_2 {
            return (RollEnd::Equator, p);
        }
        let (sin0, cos0) = th0.sin_cos();
        let at = |th: Real| {
            let (s, co) = th.sin_cos();
            Vec2::new(c.x + dir * l * s, c.y + l * co)
        };

        // Other discs: first entering intersection of the circle of radius l around `on`
        // with the circle of radius r + R_k around k, at an angle in [th0, pi/2].
        let reach = r + self.rmax + 1e-9 * self.grid.cell_side();
        let xa = c.x + dir * l * sin0;
        let xb = c.x + dir * l;
        let lo = Vec2::new(xa.min(xb) - reach, c.y - reach);
        let hi = Vec2::new(xa.max(xb) + reach, c.y + l * cos0 + reach);
        let mut best_th = FRAC_PI_2;
        let mut best_k: Option<usize> = None;
        self.grid.visit(lo, hi, |k| {
            if k == on {
                return;
            }
            let d = self.pos[k] - c;
            let rho2 = d.norm2();
            let m = r + self.rad[k];
            if rho2 == 0.0 || rho2 >= (l + m) * (l + m) {
                return;
            }
            let rho = rho2.sqrt();
            let q = (l * l + rho2 - m * m) / (2.0 * l * rho);
            if !(q > -1.0 && q < 1.0) {
                return;
            }
            // Along the roll, |p(th) - p_k|^2 = l^2 + rho^2 - 2 l rho cos(th - phi): the
            // disc enters k's exclusion circle at th = phi - acos(q).
            let phi = (dir * d.x).atan2(d.y);
            let mut th = phi - q.acos();
            if th <= -PI {
                th += 2.0 * PI;
            }
            if th < th0 - ANGLE_EPS || th > best_th || (best_k.is_some() && th == best_th) {
                return;
            }
            best_th = th.max(th0);
            best_k = Some(k);
        });

        // Planes: the side plane ahead and the floor. They win ties (they are stable).
        let mut plane: Option<(Real, Vec2)> = None;
        let wall_x = if dir > 0.0 { self.bx.x_max - r } else { self.bx.x_min + r };
        let s = dir * (wall_x - c.x) / l;
        if s <= 1.0 {
            let (th, q) = if s <= sin0 {
                (th0, Vec2::new(wall_x, p.y))
            } else {
                let dy = (l * l - (wall_x - c.x) * (wall_x - c.x)).max(0.0).sqrt();
                (s.asin(), Vec2::new(wall_x, c.y + dy))
            };
            if th <= best_th + ANGLE_EPS {
                plane = Some((th, q));
            }
        }
        let floor_y = self.bx.y_floor + r;
        let cf = (floor_y - c.y) / l;
        if cf >= 0.0 {
            let (th, q) = if cf >= cos0 {
                (th0, Vec2::new(p.x, floor_y))
            } else {
                let dx = (l * l - (floor_y - c.y) * (floor_y - c.y)).max(0.0).sqrt();
                (cf.acos(), Vec2::new(c.x + dir * dx, floor_y))
            };
            let better = match plane {
                Some((tw, _)) => th <= tw,
                None => true,
            };
            if th <= best_th + ANGLE_EPS && better {
                plane = Some((th, q));
            }
        }
        if let Some((_, q)) = plane {
            return (RollEnd::Plane, q);
        }
        match best_k {
            Some(k) => {
                let q = if best_th == th0 { p } else { at(best_th) };
                (RollEnd::Disc(k), q)
            }
            None => (RollEnd::Equator, Vec2::new(c.x + dir * l, c.y)),
        }
    }

    /// x of the contact point between the disc (radius r at p) and disc k.
    fn contact_x(&self, p: Vec2, r: Real, k: usize) -> Real {
        let q = self.pos[k];
        let rk = self.rad[k];
        q.x + (p.x - q.x) * rk / (r + rk)
    }

    /// True when the centre's x lies between the x of the contact points with a and b.
    fn stable(&self, p: Vec2, r: Real, a: usize, b: usize) -> bool {
        let ca = self.contact_x(p, r, a);
        let cb = self.contact_x(p, r, b);
        ca.min(cb) <= p.x && p.x <= ca.max(cb)
    }

    /// Keeps the disc inside the planes and removes overlaps beyond rounding by nudging it
    /// up (or, against a disc above it, out along the normal).
    fn settle(&self, mut p: Vec2, r: Real) -> Vec2 {
        let clamp = |p: &mut Vec2| {
            p.x = p.x.max(self.bx.x_min + r).min(self.bx.x_max - r);
            p.y = p.y.max(self.bx.y_floor + r);
        };
        clamp(&mut p);
        let reach = r + self.rmax;
        for _ in 0..4 {
            let mut moved = false;
            let (lo, hi) = (Vec2::new(p.x - reach, p.y - reach), Vec2::new(p.x + reach, p.y + reach));
            self.grid.visit(lo, hi, |k| {
                let q = self.pos[k];
                let m = r + self.rad[k];
                let d = p - q;
                let dist2 = d.norm2();
                if dist2 >= m * m {
                    return;
                }
                let dist = dist2.sqrt();
                if m - dist <= NUDGE_TOL * r {
                    return;
                }
                if d.y >= 0.0 && d.x.abs() < m {
                    p.y = q.y + (m * m - d.x * d.x).sqrt();
                } else if dist > 0.0 {
                    p = q + d * (m / dist);
                } else {
                    p.y = q.y + m;
                }
                moved = true;
            });
            clamp(&mut p);
            if !moved {
                break;
            }
        }
        p
    }
}

#[cfg(test)]
mod tests;
