//! Analytic verification of the engine: each test states its closed form and tolerance.

mod common;

use bdem::physics::bond::BondState;
use bdem::physics::damping::{Damping, DampingModel};
use bdem::physics::law::{evaluate_pair, BreakMode, PairState, RotationRule};
use bdem::physics::math::{Real, Vec2};
use bdem::physics::particles::{sphere_mass, Motion};
use bdem::physics::timestep::{TimeStepBound, PAIR_STABILITY_MULTIPLE};
use common::tol::{assert_rel, closed_form, rel_to_expected};
use common::*;
use std::f64::consts::PI;

/// Total energy of a two-particle bonded oscillator with k_a = k_r = K:
/// E = 1/2 m1 v1^2 + 1/2 m2 v2^2 + 1/2 K delta^2 (J).
fn pair_energy(s: &bdem::physics::system::System) -> Real {
    let p = &s.particles;
    let d = delta01(s);
    0.5 * p.mass[0] * p.vel[0].norm2() + 0.5 * p.mass[1] * p.vel[1].norm2() + 0.5 * K * d * d
}

/// A bonded pair with k_a = k_r (a linear spring through delta = 0), released from an
/// overlap of 0.1 um, both free, no damping.
fn oscillator(r1: Real, r2: Real, dt: Real) -> bdem::physics::system::System {
    let d0 = 0.1e-6;
    let specs = [free(Vec2::new(0.0, 0.0), r1), free(Vec2::new(r1 + r2 - d0, 0.0), r2)];
    let mut s = system(&specs, params(law(0.5 * K, 1e-5, 0.5), dt));
    assert_eq!(s.form_bonds().unwrap(), 1);
    s
}

/// Normal oscillation: period T = 2 pi sqrt(m*/k), m* = m1 m2/(m1 + m2), measured from
/// 50 successive upward zero crossings of delta (linear interpolation), within 0.1 %.
/// The time step is 0.05 of the bound, where velocity Verlet's own period error,
/// (omega tau)^2/24, is 4e-6. Energy over 1e5 steps: its oscillation stays below
/// 1e-4 relative (the shadow-energy amplitude (omega tau)^2/8 is ~1e-5) and it does not
/// drift: the largest deviation in the last tenth of the run is within 1e-7 relative of
/// the largest in the first tenth (sampling a 3e-5 oscillation 400 times per period moves
/// its sampled maximum by up to ~4e-9; a secular drift over 1e5 steps would not fit).
#[test]
fn normal_oscillation_period_and_bounded_energy() {
    let (r1, r2) = (10e-6, 15e-6);
    let bound = TimeStepBound::new(r1, RHO, K).tau_max_s;
    let dt = 0.05 * bound;
    let mut s = oscillator(r1, r2, dt);
    let (m1, m2) = (sphere_mass(r1, RHO), sphere_mass(r2, RHO));
    let mstar = m1 * m2 / (m1 + m2);
    let t_expect = 2.0 * PI * (mstar / K).sqrt();

    let e0 = pair_energy(&s);
    let n = 100_000;
    let mut crossings = Vec::new();
    let mut prev = delta01(&s);
    let mut dev = vec![0.0; n];
    for dk in dev.iter_mut() {
        s.step().unwrap();
        let d = delta01(&s);
        if prev < 0.0 && d >= 0.0 {
            let t_prev = s.time - dt;
            crossings.push(t_prev + dt * (-prev) / (d - prev));
        }
        prev = d;
        *dk = rel_to_expected(pair_energy(&s), e0);
    }
    assert!(crossings.len() > 51, "only {} crossings", crossings.len());
    let t_meas = (crossings[50] - crossings[0]) / 50.0;
    closed_form(t_meas, t_expect, 1e-3, "period of the bonded pair, T = 2 pi sqrt(m_eff / k_r)");
    let max_dev = dev.iter().cloned().fold(0.0, Real::max);
    assert!(max_dev < 1e-4, "energy deviation {max_dev:e}");
    let first = dev[..n / 10].iter().cloned().fold(0.0, Real::max);
    let last = dev[n - n / 10..].iter().cloned().fold(0.0, Real::max);
    assert!(approx::abs_diff_eq!(last, first, epsilon = 1e-7), "energy drift: {first:e} then {last:e}");
    assert_eq!(s.bonds.intact(), 1);
}

/// CFL: on two smallest particles, velocity Verlet is stable below
/// tau_crit = sqrt(2 m / k) = PAIR_STABILITY_MULTIPLE x tau_max (5.117, see
/// `bdem::physics::timestep`). At the bound the energy stays within 5 % of its start over 1e4
/// steps (the shadow-energy amplitude at omega tau = 0.39 is ~2 %); at 0.95 of the
/// multiple it is still bounded (within a factor 20); at 1.05 of the multiple it grows
/// by more than 1e6 within 2000 steps.
#[test]
fn cfl_bound_is_stable_and_the_documented_multiple_diverges() {
    let r = 10e-6;
    let bound = TimeStepBound::new(r, RHO, K).tau_max_s;
    let run = |mult: Real, steps: usize| -> Real {
        let mut s = oscillator(r, r, mult * bound);
        let e0 = pair_energy(&s);
        let mut worst: Real = 0.0;
        for _ in 0..steps {
            s.step().unwrap();
            worst = worst.max(pair_energy(&s) / e0);
            if !worst.is_finite() || worst > 1e12 {
                break;
            }
        }
        worst
    };
    let at_bound = run(1.0, 10_000);
    assert!(at_bound < 1.05, "energy grew to {at_bound} x at the bound");
    let below = run(0.95 * PAIR_STABILITY_MULTIPLE, 10_000);
    assert!(below < 20.0, "unstable below the documented multiple: {below}");
    let above = run(1.05 * PAIR_STABILITY_MULTIPLE, 2000);
    assert!(above >= 1e6 || above.is_nan(), "no divergence above the documented multiple: {above}");
}

/// A bonded pair pulled apart at 1 m/s from a 0.2 um overlap (both particles driven):
/// f = k_r delta in overlap, f = k_a delta in the gap (k_a = k_r / 2 here), to 1e-9 of
/// k_a d_crit at every step, until the first step with delta <= -d_crit, where the force
/// is 0 and the bond is recorded broken in tension at that step; it stays 0 after.
#[test]
fn bond_breaks_at_d_crit_in_tension() {
    let (r, d_crit, dt, v) = (12.5e-6, 0.5e-6, 1e-10, 1.0);
    let mut l = law(0.5 * K, d_crit, 0.5);
    l.k_a = 0.5 * K;
    let specs =
        [driven(Vec2::new(0.0, 0.0), r, Vec2::ZERO), driven(Vec2::new(2.0 * r - 0.2e-6, 0.0), r, Vec2::new(v, 0.0))];
    let mut s = system(&specs, params(l, dt));
    assert_eq!(s.form_bonds().unwrap(), 1);
    let tol = 1e-9 * l.k_a * d_crit;
    let mut broke_at = None;
    let mut steps = 0;
    for k in 1..=12000u64 {
        s.step().unwrap();
        let d = delta01(&s);
        let f = s.particles.contact_force[1].x;
        if broke_at.is_none() && d <= -d_crit {
            broke_at = Some(k);
        }
        let expect = match broke_at {
            Some(_) => 0.0,
            None if d > 0.0 => K * d,
            None => l.k_a * d,
        };
        assert!(approx::abs_diff_eq!(f, expect, epsilon = tol), "step {k}: delta {d:e}, force {f:e}, law {expect:e}");
        steps = k;
    }
    let b = broke_at.expect("bond must break");
    assert!(steps > b + 100);
    assert_eq!(s.bonds.broken_tension, 1);
    assert_eq!(s.bonds.bonds[0].state, BondState::Tension);
    assert_eq!(s.bonds.breaks[0].step, b);
    assert_eq!(s.bonds.breaks[0].mode, BreakMode::Tension);
    // 0.7 um of travel at 0.1 nm per step: about step 7000.
    assert!((6990..=7010).contains(&b), "broke at step {b}");
}

/// A bonded pair sheared at 1 m/s at a 0.2 um initial overlap (j fixed, i driven along
/// y). Keep-norm rotation in 2D makes xi the arc integral of the tangential velocity,
/// |xi| = d0 asinh(y/d0) with d0 the initial centre distance (continuous limit; the
/// discrete sum differs by O(v tau y / d0) = 1e-17 m here). So f_t = k_t d0 asinh(y/d0)
/// to 1e-6 relative until |xi| >= d_crit, where the bond breaks in shear (within one step
/// of the closed-form crossing), then the contact slides at |f_t| = mu f_n (1e-9 relative,
/// f_n = k_r delta from the positions).
#[test]
fn bond_breaks_at_d_crit_in_shear_then_slides() {
    let (r, d_crit, dt, v, mu) = (12.5e-6, 0.5e-6, 1e-10, 1.0, 0.5);
    let k_t = 0.5 * K;
    let d0 = 2.0 * r - 0.2e-6;
    let specs = [driven(Vec2::new(0.0, 0.0), r, Vec2::ZERO), driven(Vec2::new(d0, 0.0), r, Vec2::new(0.0, v))];
    let mut s = system(&specs, params(law(k_t, d_crit, mu), dt));
    assert_eq!(s.form_bonds().unwrap(), 1);
    // Closed-form crossing: d0 asinh(y/d0) = d_crit.
    let y_break = d0 * (d_crit / d0).sinh();
    let step_break = (y_break / (v * dt)).ceil() as u64;
    let mut broke_at = None;
    for k in 1..=8000u64 {
        s.step().unwrap();
        let p = &s.particles;
        let d = p.pos[1] - p.pos[0];
        let n = d / d.norm();
        let t = n.perp();
        let f = p.contact_force[1];
        let ft = f.dot(t);
        if broke_at.is_none() && s.bonds.broken_shear == 1 {
            broke_at = Some(k);
        }
        if broke_at.is_none() {
            let y = p.pos[1].y;
            let expect = -k_t * d0 * (y / d0).asinh();
            assert_rel(ft, expect, 1e-6, format_args!("step {k}: f_t against the closed form"));
        } else {
            let fn_expect = K * delta01(&s);
            assert_rel(f.dot(n), fn_expect, 1e-9, format_args!("step {k}: f_n against k_r delta"));
            assert_rel(ft.abs(), mu * fn_expect, 1e-9, format_args!("step {k}: sliding |f_t| against mu f_n"));
            assert!(ft < 0.0, "friction opposes the motion");
        }
    }
    let b = broke_at.expect("bond must break in shear");
    assert!(b.abs_diff(step_break) <= 1, "broke at step {b}, closed form {step_break}");
    assert_eq!(s.bonds.bonds[0].state, BondState::Shear);
    assert_eq!(s.bonds.broken_tension, 0);
}

/// Rotation rule on an orbit, law level: j fixed at the origin, i moved on a circle of
/// radius r by theta per step (exact positions; v_rel = chord / tau, as velocity Verlet
/// gives a prescribed particle). The chord's tangential part at the new normal is
/// r sin(theta), so after N sticking steps: keep-norm |xi| = N r sin(theta) (the norm is
/// kept through every turn); projection xi = r sin(theta) (1 - cos^N theta)/(1 - cos
/// theta). Both to 1e-12 relative, for theta = 1e-3 and 1e-2 rad.
#[test]
fn orbit_follows_the_rotation_rules() {
    let (rs, r, tau) = (25e-6, 24.9e-6, 1e-10);
    for theta in [1e-3, 1e-2] {
        for rule in [RotationRule::KeepNorm, RotationRule::Project] {
            let mut l = law(K, 0.0, 1e6);
            l.rotation = rule as u32;
            let mut st = PairState::default();
            let n_steps = 150;
            let mut prev = Vec2::new(r, 0.0);
            for k in 1..=n_steps {
                let phi = k as Real * theta;
                let d = Vec2::new(r * phi.cos(), r * phi.sin());
                let o = evaluate_pair(&l, d, rs, (d - prev) / tau, tau, &mut st);
                assert!(o.broke.is_none());
                prev = d;
            }
            let n = n_steps as Real;
            let expect = match rule {
                RotationRule::KeepNorm => n * r * theta.sin(),
                RotationRule::Project => {
                    // 1 - cos(theta) = 2 sin^2(theta/2) and 1 - cos^N = -expm1(N ln cos),
                    // written without cancellation so the closed form itself holds 1e-15.
                    let one_minus_cos = 2.0 * (0.5 * theta).sin().powi(2);
                    let one_minus_cos_n = -(n * (-one_minus_cos).ln_1p()).exp_m1();
                    r * theta.sin() * one_minus_cos_n / one_minus_cos
                }
            };
            assert_rel(st.xi.norm(), expect, 1e-12, format_args!("{rule:?} theta {theta}: |xi|"));
        }
    }
}

/// The same orbit through the engine: particle 1 driven around a fixed particle 0 by
/// setting its prescribed velocity to (target - r)/tau before each step; with keep-norm
/// the spring's norm after N steps is N r sin(theta) (1e-9 relative: positions now carry
/// rounding from r += tau v), and the tangential force is k_t times it.
#[test]
fn orbit_through_the_engine_keeps_the_norm() {
    let (rad, r, tau, theta) = (12.5e-6, 24.9e-6, 1e-10, 1e-3);
    let specs = [driven(Vec2::ZERO, rad, Vec2::ZERO), driven(Vec2::new(r, 0.0), rad, Vec2::ZERO)];
    let mut s = system(&specs, params(law(K, 0.0, 1e6), tau));
    let n_steps = 150;
    for k in 1..=n_steps {
        let phi = k as Real * theta;
        let target = Vec2::new(r * phi.cos(), r * phi.sin());
        s.particles.vel[1] = (target - s.particles.pos[1]) / tau;
        s.step().unwrap();
    }
    let xi = s.neighbors.pairs[0].state.xi.norm();
    let expect = n_steps as Real * r * theta.sin();
    closed_form(xi, expect, 1e-9, "|xi| after the orbit through the engine");
    let p = &s.particles;
    let n = (p.pos[1] - p.pos[0]) / (p.pos[1] - p.pos[0]).norm();
    closed_form(p.contact_force[1].dot(n.perp()).abs(), K * expect, 1e-9, "|f_t| = k_t |xi| after the orbit");
    assert_eq!(p.motion[1], Motion::Prescribed);
}

/// Momentum: 150 free particles, some bonded, colliding with friction, no walls, gravity
/// or damping. Pair forces are equal and opposite, so sum m v is conserved up to the
/// rounding of the per-particle sums: |dP| <= 1e-12 sum m |v| over 5000 steps.
#[test]
fn momentum_is_conserved_without_walls_gravity_or_damping() {
    let mut specs = Vec::new();
    let mut seed: u64 = 12345;
    let mut rnd = || {
        seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (seed >> 11) as Real / (1u64 << 53) as Real
    };
    for iy in 0..10 {
        for ix in 0..15 {
            let r = 10e-6 + 5e-6 * rnd();
            let pos = Vec2::new(ix as Real * 28e-6 + 2e-6 * rnd(), iy as Real * 28e-6 + 2e-6 * rnd());
            let mut sp = free(pos, r);
            sp.vel = Vec2::new(rnd() - 0.5, rnd() - 0.5) * 2.0;
            specs.push(sp);
        }
    }
    let tau = 0.5 * TimeStepBound::new(10e-6, RHO, K).tau_max_s;
    let mut s = system(&specs, params(law(0.7 * K, 3e-6, 0.3), tau));
    let nb = s.form_bonds().unwrap();
    assert!(nb > 20, "some pairs must be bonded, got {nb}");
    let p0 = s.particles.momentum();
    let scale: Real = (0..s.particles.len()).map(|i| s.particles.mass[i] * s.particles.vel[i].norm()).sum();
    s.run(5000).unwrap();
    let dp = (s.particles.momentum() - p0).norm();
    assert!(dp <= 1e-12 * scale, "momentum changed by {dp:e} (scale {scale:e})");
    assert!(s.bonds.broken_tension + s.bonds.broken_shear > 0, "the test should exercise breaks too");
}

/// Viscous damping acts with the half-step velocity: one particle, constant c, no
/// contacts, gravity g. The scheme is v^{n+1/2} = v^n + tau/2 a^n,
/// a^{n+1} = g - (c/m) v^{n+1/2}, which is the leapfrog v_{n+1/2} = v_{n-1/2} + tau (g -
/// (c/m) v_{n-1/2})-type recursion of YADE and LIGGGHTS; the velocity converges to the
/// terminal value m g / c (closed form of the continuous equation), within 1e-9 relative
/// after 40 relaxation times.
#[test]
fn damping_reaches_terminal_velocity() {
    let r = 10e-6;
    let m = sphere_mass(r, RHO);
    let c = 1e-6; // kg/s; relaxation time m/c = 1.1e-5 s
    let tau = 1e-8;
    let mut p = params(law(K, 0.0, 0.0), tau);
    p.gravity = Vec2::new(0.0, -9.81);
    let mut s = system(&[free(Vec2::ZERO, r)], p);
    s.set_damping(&Damping { model: DampingModel::Constant, gamma: 0.0, c_kg_per_s: c, c_per_radius: 0.0 });
    let steps = (40.0 * m / c / tau) as u64;
    s.run(steps).unwrap();
    let v_term = -m * 9.81 / c;
    closed_form(s.particles.vel[0].y, v_term, 1e-9, "terminal velocity under viscous damping");
}
