//! The diametral (Brazilian) test against the closed form of its disc and the place of its
//! first breaks (docs/model.md §9).

mod common;

use bdem::deck::presets::preset;
use bdem::deck::Deck;
use bdem::physics::math::{Real, Tensor2};
use bdem::physics::measure::stress::pc_stress_sum;
use bdem::physics::particles::Group;
use bdem::protocol::loading::diametral::{disc_stress, isotropic_spring_disc_stress, tensile_strength};
use bdem::protocol::{start, LoadingPhase, Quiet, RunOptions};
use common::tol::closed_form;
use std::f64::consts::PI;

/// The deck of the closed-form test: 3400 particles of the paper's radii in a box 1300 um
/// wide, the disc D = 1300 um cut from it (about 2100 particles), loaded at 0.05 m/s (a
/// quarter of the paper's speed, so that the platens' forces differ by less than 10 %
/// at the loads compared).
fn dense_disc(seed: u64) -> Deck {
    let o: Vec<String> = [
        "sample.n_particles=3400".to_string(),
        "sample.box_width_m=1300e-6".into(),
        "sample.box_height_m=1800e-6".into(),
        "loading.wall_speed_m_per_s=0.05".into(),
        "loading.eps_max=0.012".into(),
        "loading.record_every_strain=2e-4".into(),
        format!("sample.seed={seed}"),
    ]
    .to_vec();
    Deck::from_toml_with_overrides(preset("diametral").unwrap(), &o).unwrap()
}

/// The P&C stress (tension positive here, as in the closed forms) of the material
/// particles whose centres lie within `a` of the disc's centre, over their own volume
/// t sum pi R^2 / phi (phi the disc's packing fraction), and how many they are. The
/// centre is on the loaded diameter (x = w/2) half-way between the platens.
fn central_stress(c: &LoadingPhase, a: Real, phi: Real) -> (Tensor2, usize) {
    let p = &c.system.particles;
    let xc = 0.5 * c.walls.width;
    let yc = p.pos[c.bottom].y + c.walls.radius + 0.5 * c.height();
    let inside = |i: usize| {
        let (dx, dy) = (p.pos[i].x - xc, p.pos[i].y - yc);
        p.group[i] == Group::Material && p.active[i] && dx * dx + dy * dy <= a * a
    };
    let t = c.plan.thickness_m;
    let ids: Vec<usize> = (0..p.len()).filter(|&i| inside(i)).collect();
    let volume: Real = ids.iter().map(|&i| PI * p.radius[i] * p.radius[i] * t / phi).sum();
    (pc_stress_sum(&c.system, inside).scale(-1.0 / volume), ids.len())
}

/// The stress at the centre of a dense bonded disc before its first break, against the
/// closed form of the model's disc.
///
/// The paper's particles do not rotate and its bonds have k_t = k_r = k_a, so each pair
/// force is k (u_j - u_i): such a lattice is not a classical elastic solid (a rigid
/// rotation loads it) and the classical disc's centre stress (2F/(pi D t), -6F/(pi D t),
/// ratio -1/3; `disc_stress`) is not its answer. Its own closed form
/// (`isotropic_spring_disc_stress`, docs/model.md §9) is sigma_xx = 0 and
/// sigma_yy = -4F/(pi D t) at the centre, and the mean over a centred region equals the
/// centre value (a harmonic field).
///
/// Compared: the increment of the P&C stress of the particles within R/4 of the centre
/// (about 130) since the platen touched (the residual stress of bonding taken off),
/// at the last record before the first loading break, F the mean of the platens' forces
/// there. Tolerances: sigma_yy within 6 % of -4F/(pi D t); |sigma_xx| and
/// |sigma_xx / sigma_yy| at most 0.05 (against the scale 4F/(pi D t) for the first).
/// Measured on two packings (seeds 1, 2): sigma_yy 2.6 and 0.1 % low, |sigma_xx| 0.06 and
/// 0.26 % of the scale. Why they are not zero: the deposited packing's fabric is anisotropic (the
/// lattice's Laplacian is then anisotropic and the centre value shifts by the order of
/// its anisotropy, a few per cent), the region holds about 130 particles (its own
/// granular scatter, of the same order), and the unbonded contacts and the residual
/// forces of bonding make the pair law not exactly k (u_j - u_i). The tolerance on sigma_yy
/// is a little over twice the larger error measured; the one on sigma_xx a tenth of the
/// classical disc's value (half the scale), which it thus tells apart.
///
/// The classical elastic disc's values are printed beside them: they differ by
/// 100 % for sigma_xx and 33 % for sigma_yy, and do not apply to this model (they will to
/// rotating particles, the issue that adds rotation).
#[test]
fn centre_stress_matches_the_isotropic_spring_disc() {
    for seed in [1u64, 2] {
        let deck = dense_disc(seed);
        let mut c = start(&deck, &RunOptions::default(), &mut Quiet).unwrap();
        let (d, t) = (c.plan.span_m, c.plan.thickness_m);
        let r = 0.5 * d;
        let phi = c.area / (PI * r * r);
        let n_disc = {
            let p = &c.system.particles;
            (0..p.len()).filter(|&i| p.group[i] == Group::Material && p.active[i]).count()
        };
        assert!(n_disc >= 2000, "a dense disc of at least 2000 particles: {n_disc}");
        let before = c.system.bonds.broken_tension + c.system.bonds.broken_shear;
        let (s0, _) = central_stress(&c, 0.25 * r, phi);
        let mut last_intact = None;
        c.run_records(&mut Quiet, &mut |c| {
            let broken = c.system.bonds.broken_tension + c.system.bonds.broken_shear;
            if broken == before {
                let rec = *c.records.last().unwrap();
                let (s, n) = central_stress(c, 0.25 * r, phi);
                last_intact = Some((rec, s, n));
            }
            Ok(broken == before)
        })
        .unwrap();
        let (rec, s, n) = last_intact.expect("the disc is loaded before its first break");
        let (f_top, f_bottom) = (rec.sigma_yy_wall_pa * d * t, rec.sigma_yy_bottom_wall_pa * d * t);
        let f = 0.5 * (f_top + f_bottom);
        assert!((f_top - f_bottom).abs() <= 0.1 * f_top, "near equilibrium: F_top {f_top:e}, F_bottom {f_bottom:e}");
        let (sxx, syy) = (s.xx - s0.xx, s.yy - s0.yy);
        let (exx, eyy, _) = isotropic_spring_disc_stress(f, r, t, 0.0, 0.0);
        let (cxx, cyy, _) = disc_stress(f, r, t, 0.0, 0.0);
        let scale = 2.0 * tensile_strength(f, d, t);
        println!(
            "seed {seed}: {n_disc} particles in the disc, {n} in the region, eps {:.4}, F {f:.4e} N \
             (top {f_top:.4e}, bottom {f_bottom:.4e}): sigma_xx {sxx:.4e} Pa (model {exx:e}, classical {cxx:.4e}), \
             sigma_yy {syy:.4e} Pa (model {eyy:.4e}, classical {cyy:.4e})",
            rec.eps_yy
        );
        assert!(n >= 100, "the region holds enough particles to average: {n}");
        closed_form(syy, eyy, 0.06, &format!("centre sigma_yy / (-4F/(pi D t)), seed {seed}"));
        assert!(sxx.abs() <= 0.05 * scale, "seed {seed}: |sigma_xx| = {:e} of 4F/(pi D t)", sxx.abs() / scale);
        assert!((sxx / syy).abs() <= 0.05, "seed {seed}: sigma_xx / sigma_yy = {:e}", sxx / syy);
    }
}
