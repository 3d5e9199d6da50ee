//! Contact stress against wall stress in a quasi-static elastic state, confined and
//! unconfined.
//!
//! For a sample in equilibrium the P&C sum over its particles reduces to the boundary
//! contacts: with frictionless walls (mu_wall = 0) only the top and bottom rows carry
//! y-forces, so sigma_yy V = F h (h the distance between the contact points on top and
//! bottom), i.e. sigma_yy(contacts) = F / (w t) = sigma_yy(wall) up to the overlap/2 at
//! the walls (~1e-4 of h) and the sample's weight (~1e-9 of F). Tolerance 1 %.
//! Unconfined, nothing pushes on the sides, so sigma_xx = 0 (|sigma_xx| < 1 % of
//! sigma_yy); confined, the side walls push back and sigma_xx is a sizeable fraction.

#[path = "common/tol.rs"]
mod tol;

use bdem::deck::{presets::preset, Deck};
use bdem::physics::math::Vec2;
use bdem::physics::measure::stress;
use bdem::physics::particles::Group;
use bdem::protocol::{prepare, relax, Quiet, RunOptions};

/// Presses the top wall 0.3 % into the prepared sample, holds it, lets it come to rest;
/// returns (sigma_yy contacts, sigma_yy wall, sigma_yy bottom wall, sigma_xx contacts).
fn loaded_state(confinement: &str) -> (f64, f64, f64, f64) {
    let deck = Deck::from_toml_with_overrides(
        preset("small").unwrap(),
        &["contact.mu_wall=0.0".into(), "gravity.g_m_per_s2=0.0".into(), format!("loading.confinement={confinement}")],
    )
    .unwrap();
    let prep = prepare(&deck, &RunOptions::default(), &mut Quiet).unwrap();
    let rw = prep.walls.radius;
    let w = prep.walls.width;
    let t = deck.sample.thickness();
    let mut s = prep.system;
    let sides = s.particles.group_indices(Group::Left).len() + s.particles.group_indices(Group::Right).len();
    assert_eq!(sides == 0, confinement == "unconfined", "side walls present only when confined");
    let top = s.particles.group_indices(Group::Top);
    let bottom = s.particles.group_indices(Group::Bottom);
    let y_top = (0..s.particles.len())
        .filter(|&i| s.particles.group[i] == Group::Material)
        .map(|i| s.particles.pos[i].y + s.particles.radius[i])
        .fold(f64::NEG_INFINITY, f64::max);
    let speed = 0.2;
    let steps = (0.003 * y_top / (speed * s.params.dt)) as u64;
    for &k in &top {
        s.particles.pos[k].y = y_top + rw;
        s.particles.vel[k] = Vec2::new(0.0, -speed);
    }
    s.rebuild().unwrap();
    s.refresh_forces();
    s.run(steps).unwrap();
    for &k in &top {
        s.particles.vel[k] = Vec2::ZERO;
    }
    relax(&mut s, 200_000, 1e-5, "hold", &mut Quiet).unwrap();
    assert_eq!(s.bonds.broken_tension + s.bonds.broken_shear, 0, "elastic state: no breaks");
    let h = (s.particles.pos[top[0]].y - rw) - (s.particles.pos[bottom[0]].y + rw);
    let st = stress::material_stress(&s, w * h * t);
    let wall = stress::group_force(&s, Group::Top).y / (w * t);
    let bottom_f = -stress::group_force(&s, Group::Bottom).y / (w * t);
    (st.yy, wall, bottom_f, st.xx)
}

#[test]
fn contact_stress_equals_wall_stress_when_quasi_static() {
    for c in ["confined", "unconfined"] {
        let (contacts, wall, bottom, sxx) = loaded_state(c);
        let err = tol::rel_to_expected(contacts, wall);
        eprintln!("{c}: sigma_yy contacts {contacts:e} Pa, wall {wall:e} Pa (rel. diff {err:e}), bottom {bottom:e}, sigma_xx {sxx:e}");
        assert!(wall > 1e6, "{c}: the sample must be loaded: sigma_wall = {wall:e} Pa");
        // Relative to the wall stress (the reference measure).
        tol::assert_rel(contacts, wall, 0.01, format_args!("{c}: sigma_yy from the contacts against the wall's"));
        tol::assert_rel(bottom, wall, 0.01, format_args!("{c}: bottom wall stress against the top's"));
    }
}
