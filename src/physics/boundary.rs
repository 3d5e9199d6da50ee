//! Wall particles (docs/model.md §5).
//!
//! The box is [0, w] x [0, H] between the walls' inner surfaces. Walls are rows of
//! fixed particles of radius R_w (default R_min) spaced s = `spacing_over_diameter` x 2 R_w
//! (default touching):
//!
//! * bottom row, centres at y = -R_w; top row, centres at y = H + R_w (later brought down
//!   to the top of the packing); both over x in [-margin, w + margin], margin = 0 when
//!   confined and `unconfined_margin_over_width` x w when unconfined (so the sample keeps
//!   its support while it widens);
//! * left and right columns, centres at x = -R_w and x = w + R_w, from the corner
//!   (y = -R_w) up to the height of the box; in the unconfined test they are removed after
//!   bonding.
//!
//! Wall particles are prescribed (infinite mass), never bonded, and interact with
//! material particles through the unbonded law.

use crate::physics::math::{Real, Vec2};
use crate::physics::particles::{Group, ParticleSpec};

/// The layout of the walls.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WallLayout {
    /// Inner width w (m).
    pub width: Real,
    /// Inner height H of the box (m).
    pub height: Real,
    /// Wall particle radius R_w (m).
    pub radius: Real,
    /// Centre spacing s (m).
    pub spacing: Real,
    /// Extension of the bottom and top rows beyond each side (m).
    pub margin: Real,
}

/// Centres of a row of particles spaced about `s` over the span [x0, x1] of their
/// surfaces: n = max(1, round((x1 - x0) / s)) particles at x0 + (k + 1/2) (x1 - x0)/n.
fn row(x0: Real, x1: Real, s: Real) -> Vec<Real> {
    let n = (((x1 - x0) / s).round() as usize).max(1);
    let step = (x1 - x0) / n as Real;
    (0..n).map(|k| x0 + (k as Real + 0.5) * step).collect()
}

impl WallLayout {
    /// All wall particles: bottom, top, left, right (in that order).
    pub fn particles(&self, density: Real) -> Vec<ParticleSpec> {
        let r = self.radius;
        let mut out = Vec::new();
        let xs = row(-self.margin, self.width + self.margin, self.spacing);
        for &x in &xs {
            out.push(ParticleSpec::wall(Vec2::new(x, -r), r, density, Group::Bottom));
        }
        for &x in &xs {
            out.push(ParticleSpec::wall(Vec2::new(x, self.height + r), r, density, Group::Top));
        }
        let first = if self.margin > 0.0 { 1 } else { 0 };
        let n_col = ((self.height + 2.0 * r) / self.spacing).ceil() as usize + 1;
        for (g, x) in [(Group::Left, -r), (Group::Right, self.width + r)] {
            for k in first..n_col {
                out.push(ParticleSpec::wall(Vec2::new(x, -r + k as Real * self.spacing), r, density, g));
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The paper box: 63 touching particles per row (1260 um / 20 um), columns from the
    /// corner to above the box; no wall particle lies inside the box.
    #[test]
    fn paper_box_walls() {
        let l = WallLayout { width: 1260e-6, height: 2520e-6, radius: 10e-6, spacing: 20e-6, margin: 0.0 };
        let w = l.particles(2630.0);
        let bottom = w.iter().filter(|p| p.group == Group::Bottom).count();
        assert_eq!(bottom, 63);
        for p in &w {
            let inside = p.pos.x - p.radius > -1e-12
                && p.pos.x + p.radius < 1260e-6 + 1e-12
                && p.pos.y - p.radius > -1e-12
                && p.pos.y < 2520e-6;
            assert!(!inside, "wall particle inside the box at {:?}", p.pos);
        }
        let top_left = w.iter().filter(|p| p.group == Group::Left).map(|p| p.pos.y).fold(0.0, Real::max);
        assert!(top_left >= 2520e-6);
    }
}
