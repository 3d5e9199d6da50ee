//! Elastic constants of a bonded hexagonal lattice against the closed form.
//!
//! Equal discs of diameter d on a triangular lattice, every neighbour pair bonded with
//! normal stiffness k_n (k_a = k_r) and tangential stiffness k_t, thickness t. Under a
//! uniform strain each bond's relative displacement is eps . l; summing the bond forces
//! over the six directions (sum n n = 3 I, sum n n n n = 3/4 (dd + dd + dd)) over a cell
//! of area (sqrt 3 / 2) d^2 gives an isotropic 2D material with
//!
//! ```text
//! lambda = (sqrt 3 / 4)(k_n - k_t)/t,  mu = (sqrt 3 / 4)(k_n + k_t)/t
//! C11 = lambda + 2 mu = (sqrt 3 / 4)(3 k_n + k_t)/t,  C12 = lambda = (sqrt 3 / 4)(k_n - k_t)/t
//! E = (C11^2 - C12^2)/C11 = 2 sqrt 3 k_n (k_n + k_t) / ((3 k_n + k_t) t)
//! nu = C12 / C11 = (k_n - k_t) / (3 k_n + k_t)
//! ```
//! (k_t = 0 gives the classical E = 2 k_n / (sqrt 3 t), nu = 1/3.)

mod common;

use bdem::physics::damping::{Damping, DampingModel};
use bdem::physics::math::{Real, Vec2};
use bdem::physics::measure::stress;
use bdem::physics::particles::ParticleSpec;
use common::tol::{closed_form, rel_to_expected};
use common::*;

/// Uniaxial strain eps_yy = -1e-4 (compression) imposed on the outer ring of a 24 x 24
/// lattice (driven particles moving affinely), interior free and damped; after the ramp
/// and a relaxation the P&C stress of the interior particles gives C11 = sigma_yy/eps and
/// C12 = sigma_xx/eps, hence E and nu, which must match the closed form within 1 %.
/// Checked for k_t = 0.5 k_n and k_t = k_n.
#[test]
fn hexagonal_lattice_modulus_and_poisson_ratio() {
    for kt_ratio in [0.5, 1.0] {
        let (e, nu, e_cf, nu_cf) = lattice_constants(kt_ratio);
        eprintln!(
            "k_t/k_n = {kt_ratio}: E = {e:e} (closed form {e_cf:e}, rel. error {:e}), nu = {nu} (closed form {nu_cf})",
            rel_to_expected(e, e_cf)
        );
        closed_form(e, e_cf, 0.01, &format!("hexagonal lattice E, k_t/k_n = {kt_ratio}"));
        // 1 % of the closed form, of at least 0.05 (nu_cf may be near 0).
        assert!(
            approx::abs_diff_eq!(nu, nu_cf, epsilon = 0.01 * nu_cf.abs().max(0.05)),
            "k_t/k_n = {kt_ratio}: nu = {nu}, closed form {nu_cf}"
        );
    }
}

fn lattice_constants(kt_ratio: Real) -> (Real, Real, Real, Real) {
    let r = 12.5e-6;
    let d = 2.0 * r;
    let t = d; // thickness
    let (nx, ny) = (24usize, 24usize);
    let h = d * (3.0f64).sqrt() / 2.0;
    let mut pos = Vec::new();
    for j in 0..ny {
        for i in 0..nx {
            let x = i as Real * d + if j % 2 == 1 { 0.5 * d } else { 0.0 };
            pos.push(Vec2::new(x, j as Real * h));
        }
    }
    let yc = (ny - 1) as Real * h / 2.0;
    let xc = (nx - 1) as Real * d / 2.0 + 0.25 * d;
    let eps = -1e-4;
    let tau = 0.5 * bdem::physics::timestep::TimeStepBound::new(r, RHO, K).tau_max_s;
    let ramp = 4000u64;
    let rate = eps / (ramp as Real * tau); // d eps / dt
    let ring = |i: usize, j: usize| i == 0 || j == 0 || i == nx - 1 || j == ny - 1;
    let mut specs: Vec<ParticleSpec> = Vec::new();
    for j in 0..ny {
        for i in 0..nx {
            let p = pos[j * nx + i];
            specs.push(if ring(i, j) { driven(p, r, Vec2::new(0.0, rate * (p.y - yc))) } else { free(p, r) });
        }
    }
    let mut l = law(kt_ratio * K, 0.1 * r, 1e6);
    l.k_a = K;
    let mut s = system(&specs, params(l, tau));
    s.set_damping(&Damping { model: DampingModel::Dimensionless, gamma: 0.7, c_kg_per_s: 0.0, c_per_radius: 0.0 });
    let nb = s.form_bonds().unwrap();
    // 3 bonds per particle in the bulk, fewer on the edges.
    assert!(nb > 3 * (nx - 2) * (ny - 2), "bonds {nb}");
    s.run(ramp).unwrap();
    for k in 0..s.particles.len() {
        if s.particles.motion[k] == bdem::physics::particles::Motion::Prescribed {
            s.particles.vel[k] = Vec2::ZERO;
        }
    }
    s.run(20000).unwrap();
    assert_eq!(s.bonds.intact(), nb, "no bond may break at this strain");
    let ke = s.particles.kinetic_energy();
    let n_int = (nx - 2) * (ny - 2);
    let interior = |k: usize| !ring(k % nx, k / nx);
    let cell = (3.0f64).sqrt() / 2.0 * d * d * (1.0 + eps);
    let sum = stress::pc_stress_sum(&s, interior);
    let v = n_int as Real * cell * t;
    // LoadingPhase positive: eps < 0 gives sigma > 0.
    let c11 = sum.yy / v / -eps;
    let c12 = sum.xx / v / -eps;
    let e = (c11 * c11 - c12 * c12) / c11;
    let nu = c12 / c11;
    let (kn, kt) = (K, kt_ratio * K);
    let e_cf = 2.0 * (3.0f64).sqrt() * kn * (kn + kt) / ((3.0 * kn + kt) * t);
    let nu_cf = (kn - kt) / (3.0 * kn + kt);
    // The interior must have come to rest: its kinetic energy is negligible next to the
    // elastic energy 1/2 C11 eps^2 V.
    assert!(ke < 1e-6 * 0.5 * c11 * eps * eps * v, "not relaxed: kinetic energy {ke:e}");
    let _ = xc;
    (e, nu, e_cf, nu_cf)
}
