//! Contact stress against wall stress in a quasi-static elastic state.
//!
//! For a sample in equilibrium the P&C sum over its particles reduces to the boundary
//! contacts: with frictionless walls (mu_wall = 0) only the top and bottom rows carry
//! y-forces, so sigma_yy V = F h (h the distance between the contact points on top and
//! bottom), i.e. sigma_yy(contacts) = F / (w t) = sigma_yy(wall) up to the overlap/2 at
//! the walls (~1e-4 of h) and the sample's weight (~1e-9 of F). Tolerance 1 %.

use bdem::deck::{presets::preset, Deck};
use bdem::math::Vec2;
use bdem::particles::Group;
use bdem::protocol::uniaxial::{prepare, relax, Quiet, RunOptions};

#[test]
fn contact_stress_equals_wall_stress_when_quasi_static() {
    let deck = Deck::from_toml_with_overrides(
        preset("small").unwrap(),
        &["contact.mu_wall=0.0".into(), "gravity.g_m_per_s2=0.0".into()],
    )
    .unwrap();
    let prep = prepare(&deck, &RunOptions::default(), &mut Quiet).unwrap();
    let rw = prep.walls.radius;
    let w = prep.walls.width;
    let t = deck.sample.thickness();
    let mut s = prep.system;
    let top = s.particles.group_indices(Group::Top);
    let bottom = s.particles.group_indices(Group::Bottom);
    let y_top = (0..s.particles.len())
        .filter(|&i| s.particles.group[i] == Group::Material)
        .map(|i| s.particles.pos[i].y + s.particles.radius[i])
        .fold(f64::NEG_INFINITY, f64::max);
    // Press the top wall 0.3 % into the packing, then hold it and let the sample settle.
    let h0 = y_top;
    let speed = 0.2;
    let steps = (0.003 * h0 / (speed * s.params.dt)) as u64;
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
    let h = (s.particles.pos[top[0]].y - rw) - (s.particles.pos[bottom[0]].y + rw);
    let contacts = s.material_stress(w * h * t).yy;
    let wall = s.group_force(Group::Top).y / (w * t);
    assert!(wall > 1e7, "the sample must be loaded: sigma_wall = {wall:e} Pa");
    assert_eq!(s.bonds.broken_tension + s.bonds.broken_shear, 0, "elastic state: no breaks");
    let err = (contacts - wall).abs() / wall;
    eprintln!("sigma_yy contacts {contacts:e} Pa, wall {wall:e} Pa, relative difference {err:e}");
    assert!(err < 0.01, "sigma_yy contacts {contacts:e} vs wall {wall:e}: {err:e}");
    // The bottom wall carries the same load (equilibrium).
    let bottom_f = -s.group_force(Group::Bottom).y / (w * t);
    assert!((bottom_f - wall).abs() / wall < 0.01, "bottom {bottom_f:e} vs top {wall:e}");
}
