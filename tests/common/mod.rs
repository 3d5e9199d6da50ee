//! Builders shared by the analytic tests: small systems made by hand; `tol`, the
//! tolerance conventions every test uses.
#![allow(dead_code)]

pub mod tol;

use bdem::physics::damping::Damping;
use bdem::physics::law::{ContactParams, RotationRule};
use bdem::physics::math::{Real, Vec2};
use bdem::physics::particles::{sphere_mass, Group, Motion, ParticleSpec, Particles};
use bdem::physics::system::{SimParams, System};

pub const RHO: Real = 2630.0;
pub const K: Real = 1.28e6;

/// Law parameters with k_r = k_a = K unless changed.
pub fn law(k_t: Real, d_crit: Real, mu: Real) -> ContactParams {
    ContactParams { k_r: K, k_a: K, k_t, d_crit, mu, rotation: RotationRule::KeepNorm as u32, _pad: 0 }
}

/// Dynamics parameters: no gravity, the given law for both pair classes.
pub fn params(l: ContactParams, dt: Real) -> SimParams {
    SimParams { material: l, wall: ContactParams { d_crit: 0.0, ..l }, gravity: Vec2::ZERO, dt, skin: 2e-6 }
}

/// A bondable particle that is integrated.
pub fn free(pos: Vec2, r: Real) -> ParticleSpec {
    ParticleSpec::material(pos, r, RHO)
}

/// A bondable particle that moves with a prescribed velocity (a test actuator).
pub fn driven(pos: Vec2, r: Real, vel: Vec2) -> ParticleSpec {
    ParticleSpec {
        pos,
        vel,
        radius: r,
        mass: sphere_mass(r, RHO),
        motion: Motion::Prescribed,
        bondable: true,
        group: Group::Material,
    }
}

/// A system from specs (no damping unless set later).
pub fn system(specs: &[ParticleSpec], p: SimParams) -> System {
    let mut s = System::new(Particles::from_specs(specs), p).expect("system");
    s.set_damping(&Damping::NONE);
    s
}

/// Overlap delta of particles 0 and 1 (m).
pub fn delta01(s: &System) -> Real {
    let p = &s.particles;
    p.radius[0] + p.radius[1] - (p.pos[0] - p.pos[1]).norm()
}
