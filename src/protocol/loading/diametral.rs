//! The diametral compression test (Brazilian test; the side crushing of ASTM D4179 for
//! tablets and D6175 for extrudates): a disc of diameter D cut from the packed assembly
//! before bonding ([`crate::protocol::specimen::Shape::Disc`]) is loaded across a diameter
//! between the bottom row and the top platen closing at constant speed (docs/model.md §9).
//!
//! The 2D model is a slice of thickness t, so the platen force F (N) is the force on a
//! cylinder of length t: the line load F / t is the D6175 number (N/mm), and the tensile
//! strength of the Brazilian test is sigma_t = 2 F_peak / (pi D t) (the elastic disc's
//! tension across the loaded diameter at its centre, [`disc_stress`]).
//!
//! The records are the uniaxial test's, read with D for the width: `sigma_yy_wall_pa` is
//! F_top / (D t), `eps_yy` the platen displacement over the initial gap h0 (about D).

use crate::physics::bond::BreakRecord;
use crate::physics::math::Real;
use crate::protocol::outcome::Record;
pub use crate::protocol::outcome::{Breaks, DiametralResults, FirstBreak};
use std::f64::consts::PI;

/// How many of the loading phase's first breaks `summary.json` lists.
pub const FIRST_BREAKS: usize = 10;

/// The band about the loaded diameter, as a fraction of the radius, in which a Brazilian
/// test's first breaks are expected: the elastic disc's tension 2F/(pi D t) is nearly
/// uniform over the middle of the loaded diameter and falls off across it (at |x| = R/2
/// on the horizontal diameter the tension is 0.36 of its centre value, [`disc_stress`]).
pub const FIRST_BREAK_BAND_OVER_RADIUS: Real = 0.5;

/// The disc's geometry for [`results`].
#[derive(Clone, Copy, Debug)]
pub struct Disc {
    /// x of the loaded (vertical) diameter (m).
    pub x_axis: Real,
    /// y of the centre (m).
    pub y_centre: Real,
    /// Diameter D (m).
    pub diameter: Real,
    /// Thickness t (m).
    pub thickness: Real,
    /// Material particles in the disc.
    pub n_particles: usize,
    /// Their area sum pi R^2 (m^2).
    pub area: Real,
}

/// The results of a diametral test from its records (whose `sigma_yy_wall_pa` is
/// F_top / (D t)), its breaks and the initial platen gap `h0` (m). `n_before` breaks
/// happened before loading (relaxation) and are not the test's.
pub fn results(disc: &Disc, records: &[Record], breaks: &[BreakRecord], n_before: usize, h0: Real) -> DiametralResults {
    let (d, t) = (disc.diameter, disc.thickness);
    let force = |r: &Record| r.sigma_yy_wall_pa * (d * t);
    let mut peak = 0usize;
    for (k, r) in records.iter().enumerate() {
        if force(r).is_finite() && force(r) > force(&records[peak]) {
            peak = k;
        }
    }
    let at = &records[peak];
    let last = records.last().expect("the loading phase takes its first record at the start");
    let before = records.first().map(|r| (r.broken_tension, r.broken_shear)).unwrap_or((0, 0));
    let f_peak = force(at);
    let radius = 0.5 * d;
    let first_breaks: Vec<FirstBreak> = breaks
        .iter()
        .skip(n_before)
        .take(FIRST_BREAKS)
        .map(|b| {
            let dx = (b.x_m - disc.x_axis).abs();
            FirstBreak {
                step: b.step,
                displacement_m: b.eps_yy * h0,
                mode: b.mode,
                distance_from_loaded_diameter_m: dx,
                distance_over_radius: dx / radius,
                height_above_centre_m: b.y_m - disc.y_centre,
            }
        })
        .collect();
    let mut dist: Vec<Real> = first_breaks.iter().map(|b| b.distance_over_radius).collect();
    dist.sort_by(Real::total_cmp);
    let median = match dist.len() {
        0 => None,
        n if n % 2 == 1 => Some(dist[n / 2]),
        n => Some(0.5 * (dist[n / 2 - 1] + dist[n / 2])),
    };
    DiametralResults {
        diameter_m: d,
        thickness_m: t,
        n_particles_in_disc: disc.n_particles,
        disc_packing_fraction: disc.area / (PI * radius * radius),
        peak_force_n: f_peak,
        line_load_n_per_mm: f_peak / (t * 1.0e3),
        tensile_strength_pa: tensile_strength(f_peak, d, t),
        displacement_at_peak_m: at.eps_yy * h0,
        peak_at_end_of_curve: peak + 1 == records.len(),
        bottom_force_at_peak_n: at.sigma_yy_bottom_wall_pa * (d * t),
        broken_at_peak: Breaks { tension: at.broken_tension - before.0, shear: at.broken_shear - before.1 },
        broken_in_loading: Breaks { tension: last.broken_tension - before.0, shear: last.broken_shear - before.1 },
        first_breaks,
        first_breaks_median_distance_over_radius: median,
        first_break_band_over_radius: FIRST_BREAK_BAND_OVER_RADIUS,
    }
}

/// The Brazilian test's tensile strength sigma_t = 2 F / (pi D t) (Pa) for a platen force
/// F (N), a diameter D (m) and a thickness t (m).
pub fn tensile_strength(force_n: Real, diameter_m: Real, thickness_m: Real) -> Real {
    2.0 * force_n / (PI * diameter_m * thickness_m)
}

/// The stress of an elastic disc of radius R and thickness t under two opposite point
/// loads F along the y axis, at (x, y) from its centre (Pa; tension positive, as in
/// Timoshenko & Goodier, Theory of Elasticity, §41, the superposition of two Flamant
/// half-plane solutions and a uniform tension 2F/(pi D t)):
///
/// sigma_xx = 2F/(pi D t) - (2F/(pi t)) [x^2 (R - y)/r1^4 + x^2 (R + y)/r2^4],
/// sigma_yy = 2F/(pi D t) - (2F/(pi t)) [(R - y)^3/r1^4 + (R + y)^3/r2^4],
/// sigma_xy = (2F/(pi t)) [x (R - y)^2/r1^4 - x (R + y)^2/r2^4],
///
/// with r1^2 = x^2 + (R - y)^2, r2^2 = x^2 + (R + y)^2. At the centre sigma_xx =
/// 2F/(pi D t) and sigma_yy = -6F/(pi D t). The same in plane stress and plane strain, and
/// independent of the elastic constants. Returns (sigma_xx, sigma_yy, sigma_xy).
pub fn disc_stress(force_n: Real, radius_m: Real, thickness_m: Real, x: Real, y: Real) -> (Real, Real, Real) {
    let (f, r, t) = (force_n, radius_m, thickness_m);
    let a = r - y;
    let b = r + y;
    let r1 = (x * x + a * a).powi(2);
    let r2 = (x * x + b * b).powi(2);
    let k = 2.0 * f / (PI * t);
    let uniform = 2.0 * f / (PI * 2.0 * r * t);
    let sxx = uniform - k * (x * x * a / r1 + x * x * b / r2);
    let syy = uniform - k * (a.powi(3) / r1 + b.powi(3) / r2);
    let sxy = k * (x * a * a / r1 - x * b * b / r2);
    (sxx, syy, sxy)
}

/// The stress of a disc of bonded particles that do not rotate, with equal normal and
/// tangential stiffness (k_t = k_r = k_a: each pair force is k (u_j - u_i), parallel to the
/// relative displacement), under the same two opposite loads F along the y axis, at
/// (x, y) from its centre (Pa; tension positive; returns (sigma_xx, sigma_yy, sigma_yx)).
///
/// Such a lattice is not a classical elastic solid: a rigid rotation stretches its
/// tangential springs, so the classical solution ([`disc_stress`]) does not apply. Its
/// x and y displacements decouple instead. No load acts along x (the platens are flat, so
/// their normal forces are along y), so u_x = 0 balances every particle: no pair force
/// has an x component, and sigma_xx = sigma_xy = 0 exactly (in the linear regime). The y
/// displacement is harmonic (the lattice's Laplacian; isotropic for an isotropic fabric)
/// with the loads as a point source and sink on the rim and a free rim elsewhere (a
/// vanishing normal derivative): with z = x + i y, the flux is
/// (sigma_yx, sigma_yy) = -(2 F R / (pi t)) (Im, Re)[1 / (z^2 + R^2)],
/// so at the centre sigma_yy = -4F/(pi D t), 2 times the classical tension 2F/(pi D t),
/// against the classical disc's -6F/(pi D t), and sigma_xx = 0 against its +2F/(pi D t).
/// Along the horizontal diameter sigma_yy falls as R^2 / (x^2 + R^2) (0.8 at x = R/2),
/// along the vertical one it rises as R^2 / (R^2 - y^2). A harmonic function's mean over a
/// circle is its centre value, so a centred region's average is the centre value.
pub fn isotropic_spring_disc_stress(
    force_n: Real,
    radius_m: Real,
    thickness_m: Real,
    x: Real,
    y: Real,
) -> (Real, Real, Real) {
    let (f, r, t) = (force_n, radius_m, thickness_m);
    // 1 / (z^2 + R^2) with z^2 = x^2 - y^2 + 2 i x y.
    let (re, im) = (x * x - y * y + r * r, 2.0 * x * y);
    let m = re * re + im * im;
    let (inv_re, inv_im) = (re / m, -im / m);
    let k = 2.0 * f * r / (PI * t);
    (0.0, -k * inv_re, -k * inv_im)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The closed form's centre values (2F/(pi D t) and -6F/(pi D t), no shear) and its
    /// boundary: on the rim away from the loads the traction vanishes (sigma . n = 0 at
    /// (R cos a, R sin a)), checked to 1e-12 of the centre tension at 7 points; at the
    /// horizontal diameter's end the tension is zero.
    #[test]
    fn disc_stress_has_its_centre_values_and_a_free_rim() {
        let (f, r, t) = (3.0, 0.5e-3, 20e-6);
        let s0 = tensile_strength(f, 2.0 * r, t);
        let (sxx, syy, sxy) = disc_stress(f, r, t, 0.0, 0.0);
        assert!((sxx - s0).abs() <= 1e-12 * s0);
        assert!((syy + 3.0 * s0).abs() <= 1e-12 * s0);
        assert!(sxy.abs() <= 1e-12 * s0);
        for k in 1..8 {
            let a = -1.2 + 0.3 * k as Real;
            let (c, s) = (a.cos(), a.sin());
            let (sxx, syy, sxy) = disc_stress(f, r, t, r * c, r * s);
            let (tx, ty) = (sxx * c + sxy * s, sxy * c + syy * s);
            assert!(tx.abs() <= 1e-9 * s0 && ty.abs() <= 1e-9 * s0, "traction ({tx}, {ty}) at angle {a}");
        }
        let (sxx, _, _) = disc_stress(f, r, t, r, 0.0);
        assert!(sxx.abs() <= 1e-12 * s0);
        let (half, _, _) = disc_stress(f, r, t, 0.5 * r, 0.0);
        assert!((half / s0 - 0.36).abs() < 1e-12, "the band's tension at R/2: {}", half / s0);
    }

    /// The isotropic-spring disc: -4F/(pi D t) at the centre, R^2/(x^2 + R^2) along the
    /// horizontal diameter, R^2/(R^2 - y^2) along the vertical one; no normal flux through
    /// the rim away from the loads (n . (sigma_yx, sigma_yy) = 0 at 7 points, to 1e-9 of the
    /// centre value); the flux through the horizontal diameter is the load F / t (trapezoid
    /// rule on 20001 points, to 1e-6).
    #[test]
    fn isotropic_spring_disc_has_its_centre_value_and_a_free_rim() {
        let (f, r, t) = (3.0, 0.5e-3, 20e-6);
        let s0 = tensile_strength(f, 2.0 * r, t);
        let (sxx, syy, syx) = isotropic_spring_disc_stress(f, r, t, 0.0, 0.0);
        assert!(sxx == 0.0 && syx.abs() <= 1e-12 * s0);
        assert!((syy + 2.0 * s0).abs() <= 1e-12 * s0);
        let (_, half, _) = isotropic_spring_disc_stress(f, r, t, 0.5 * r, 0.0);
        assert!((half / syy - 0.8).abs() < 1e-12);
        let (_, up, _) = isotropic_spring_disc_stress(f, r, t, 0.0, 0.5 * r);
        assert!((up / syy - 4.0 / 3.0).abs() < 1e-12);
        for k in 1..8 {
            let a = -1.2 + 0.3 * k as Real;
            let (c, s) = (a.cos(), a.sin());
            let (_, syy, syx) = isotropic_spring_disc_stress(f, r, t, r * c, r * s);
            assert!((syx * c + syy * s).abs() <= 1e-9 * s0, "normal flux at angle {a}");
        }
        let n = 20000;
        let h = 2.0 * r / n as Real;
        let flux: Real = (0..=n)
            .map(|k| {
                let w = if k == 0 || k == n { 0.5 } else { 1.0 };
                w * h * isotropic_spring_disc_stress(f, r, t, -r + k as Real * h, 0.0).1
            })
            .sum();
        assert!((flux * t + f).abs() <= 1e-6 * f, "flux {} vs F {f}", flux * t);
    }
}
