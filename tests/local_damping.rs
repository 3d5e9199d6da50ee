//! Cundall's local damping (`damping.model = "local"`, src/physics/damping.rs): closed forms.

mod common;

use bdem::physics::damping::{Damping, DampingModel};
use bdem::physics::math::{Real, Vec2};
use bdem::physics::timestep::TimeStepBound;
use common::tol::{assert_rel, closed_form, rel_to_expected};
use common::*;

fn local(alpha: Real) -> Damping {
    Damping { model: DampingModel::Local, gamma: alpha, c_kg_per_s: 0.0, c_per_radius: 0.0 }
}

/// A free particle under a constant force F = m g from rest accelerates at (1 - alpha) g:
/// the first force evaluation sees v = 0 (sign 0, no damping), every later one a
/// half-step velocity along F, so with velocity Verlet v_n = (1 - alpha) g n tau +
/// alpha g tau / 2 exactly. Checked after 1000 steps to 1e-12 relative (rounding of 2000
/// additions), and the other component stays 0.
#[test]
fn constant_force_from_rest_accelerates_at_one_minus_alpha() {
    let (r, tau, alpha, g) = (10e-6, 1e-8, 0.7, -9.81);
    let mut p = params(law(K, 0.0, 0.0), tau);
    p.gravity = Vec2::new(0.0, g);
    let mut s = system(&[free(Vec2::ZERO, r)], p);
    s.set_damping(&local(alpha));
    let n = 1000;
    s.run(n).unwrap();
    let want = (1.0 - alpha) * g * n as Real * tau + alpha * g * tau / 2.0;
    let v = s.particles.vel[0];
    closed_form(v.y, want, 1e-12, "local damping: v_y of a driven particle");
    assert_eq!(v.x, 0.0);
}

/// A linear oscillator (a free particle bonded to a fixed one, k_a = k_r = K: a linear
/// spring through delta = 0) released from rest: moving towards equilibrium the damping
/// takes alpha |F| off the spring force (stiffness (1 - alpha) K), moving away it adds it
/// ((1 + alpha) K), so energy balance gives each half-cycle's amplitude ratio
/// |x_{k+1}| / |x_k| = sqrt((1 - alpha) / (1 + alpha)), for alpha = 0.3 and 0.7. The
/// time step is 0.002 of the bound (omega tau ~ 0.004); each extremum is sampled at the
/// step where the velocity changes sign, within one step of the true turning point, so
/// delta is off by at most (omega tau)^2 / 2 ~ 1e-5 relative: tolerance 1e-5 (measured:
/// 1.4e-7 for alpha = 0.3, 1.5e-7 for 0.7).
#[test]
fn oscillator_amplitude_falls_by_the_closed_form_factor_per_half_cycle() {
    let (r, d0) = (10e-6, 0.1e-6);
    for alpha in [0.3, 0.7] {
        let bound = TimeStepBound::new(r, RHO, K).tau_max_s;
        let specs = [driven(Vec2::ZERO, r, Vec2::ZERO), free(Vec2::new(2.0 * r - d0, 0.0), r)];
        let mut s = system(&specs, params(law(0.5 * K, 1e-5, 0.5), 0.002 * bound));
        assert_eq!(s.form_bonds().unwrap(), 1);
        s.set_damping(&local(alpha));
        // extrema of delta: where the free particle's velocity changes sign
        let mut extrema = vec![delta01(&s)];
        let mut v_prev = 0.0;
        while extrema.len() < 5 {
            s.step().unwrap();
            let v = s.particles.vel[1].x;
            if v_prev != 0.0 && v * v_prev < 0.0 {
                extrema.push(delta01(&s));
            }
            v_prev = v;
            assert!(s.step < 10_000_000, "no oscillation");
        }
        let want = ((1.0 - alpha) / (1.0 + alpha)).sqrt();
        let ratios: Vec<Real> = extrema.windows(2).map(|w| (w[1] / w[0]).abs()).collect();
        eprintln!("alpha {alpha}: half-cycle ratios {ratios:?}, closed form {want}");
        for w in extrema.windows(2) {
            let ratio = (w[1] / w[0]).abs();
            assert!(w[1] * w[0] < 0.0, "extrema alternate sides: {extrema:?}");
            assert_rel(ratio, want, 1e-5, format_args!("alpha {alpha}: half-cycle ratio ({extrema:?})"));
        }
        // The record: the half-cycle ratio farthest from the closed form.
        let worst =
            ratios.iter().copied().fold(
                want,
                |w, r| {
                    if rel_to_expected(r, want) > rel_to_expected(w, want) {
                        r
                    } else {
                        w
                    }
                },
            );
        closed_form(
            worst,
            want,
            1e-5,
            &format!("local damping, alpha {alpha}: half-cycle ratio sqrt((1 - alpha) / (1 + alpha)), worst"),
        );
    }
}

/// `damping.model = "local"` needs gamma in [0, 1): the deck says so, naming the key.
#[test]
fn local_damping_gamma_must_be_a_fraction() {
    let d = bdem::deck::Deck::from_toml_with_overrides(
        bdem::deck::presets::preset("small").unwrap(),
        &["damping.model=local".into(), "damping.gamma=1.2".into()],
    );
    let e = d.unwrap_err().to_string();
    assert!(e.contains("damping.gamma") && e.contains("1.2") && e.contains("local"), "{e}");
    let ok = bdem::deck::Deck::from_toml_with_overrides(
        bdem::deck::presets::preset("small").unwrap(),
        &["damping.model=local".into(), "damping.gamma=0.7".into()],
    )
    .unwrap();
    assert_eq!(ok.damping().local_alpha(), 0.7);
    // The kernels have it too (kernels/integrate.cuh, bdem_acceleration_local;
    // tests/gpu_emulation.rs and tests/gpu_step_parity.rs prove them the CPU's bits).
    assert!(bdem::backend::cuda_supports(&ok).is_ok());
}
