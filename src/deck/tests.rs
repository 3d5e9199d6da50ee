//! Tests of the parent module.

use super::*;

/// Equal radii R: the discs' area is N pi R^2 exactly, so h0 = N pi R^2 / (0.8 W) and
/// the compression takes ceil(eps_max h0 / (v dt)) steps; the phases' caps are the
/// deck's own.
#[test]
fn step_estimate_of_equal_discs() {
    let mut d = Deck::default();
    let r = 10e-6;
    (d.sample.r_min_m, d.sample.r_max_m, d.sample.n_particles, d.sample.box_width_m) = (r, r, 1000, 1e-3);
    (d.loading.eps_max, d.loading.wall_speed_m_per_s, d.time.dt_s) = (0.1, 0.2, Some(1e-9));
    let e = d.step_estimate();
    let h0 = 1000.0 * std::f64::consts::PI * r * r / (0.8 * 1e-3);
    assert!((e.h0_m - h0).abs() <= 1e-15 * h0, "{} vs {h0}", e.h0_m);
    assert_eq!(e.compression, (0.1 * h0 / (0.2 * 1e-9)).ceil() as u64);
    assert_eq!((e.settle_max, e.relax_max), (d.packing.settle_max_steps, d.packing.post_bond_max_steps));
    assert_eq!(e.particle_steps, 1000.0 * (e.compression + e.settle_max + e.relax_max) as Real);
}
