//! Instability detection: checks the state every few steps and stops a run that has
//! blown up, naming the likely cause.
//!
//! Three symptoms, each checked every `watchdog.check_every_steps` (default 100):
//!
//! * a non-finite position or velocity (NaN or infinity);
//! * an overlap delta > `watchdog.max_overlap_over_r_min` x R_min (default 0.5): the
//!   method assumes overlaps much smaller than the radii (docs/model.md §2.4);
//! * runaway kinetic energy: the rms speed of the material particles above
//!   `watchdog.max_rms_speed_over_p_wave` x V_p (default 0.05; V_p = sqrt(E/rho) of
//!   docs/model.md §4, about 4900 m/s for the paper preset, while a quasi-static test moves at
//!   m/s), or the kinetic energy growing more than tenfold at each of 5 successive checks
//!   while the rms speed exceeds 10 m/s (growth without input: a bond-break snap raises
//!   the kinetic energy for a few checks, to an rms speed of about 4 m/s in the paper
//!   preset, and the damping absorbs it; an integration blow-up grows without end).
//!
//! The likely cause is named from the facts: a time step above the bound; a blow-up at the
//! first check of a phase (particles created overlapping, or a state changed from outside);
//! otherwise a stiffness too high for the time step.

use crate::physics::math::Real;
use crate::physics::particles::{Group, Motion};
use crate::physics::system::System;
use crate::physics::timestep::TimeStepBound;

/// Thresholds of the checks (from the deck's `[watchdog]`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WatchdogParams {
    /// Steps between checks (default 100).
    pub check_every: u64,
    /// Largest allowed overlap over R_min (default 0.5).
    pub max_overlap_over_r_min: Real,
    /// Largest allowed rms speed over the P-wave speed (default 0.05).
    pub max_rms_speed_over_p_wave: Real,
}

/// What the watchdog found.
#[derive(Clone, Debug, PartialEq)]
pub enum Symptom {
    /// Particle `particle` has a non-finite position or velocity.
    NonFinite {
        /// The particle.
        particle: usize,
    },
    /// Pair (i, j) overlaps by `delta` (m).
    Overlap {
        /// First particle.
        i: usize,
        /// Second particle.
        j: usize,
        /// Overlap (m).
        delta: Real,
    },
    /// The rms speed (m/s) ran away.
    Runaway {
        /// rms speed (m/s).
        rms_speed: Real,
        /// Kinetic energy now / at the previous check.
        growth: Real,
    },
}

/// A detected instability: what, when, and the likely cause.
#[derive(Clone, Debug, PartialEq)]
pub struct Instability {
    /// The symptom.
    pub symptom: Symptom,
    /// Step at which it was seen.
    pub step: u64,
    /// The likely cause, in words.
    pub cause: String,
    /// True when the run did not blow up but left the contact law's range of validity: an
    /// overlap beyond `watchdog.max_overlap_over_r_min` R_min with the time step below its
    /// bound and every particle slower than 1 % of the P-wave speed (a quasi-static state;
    /// typically one particle standing proud of the loaded surface carries the load). The
    /// curve up to the last good record is then a result, not garbage: the study keeps it
    /// (`stop = validity_limit` in `results.csv`, the cause in `summary.json`'s
    /// `stopped_by`).
    pub validity_limit: bool,
}

impl std::fmt::Display for Instability {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let what = match &self.symptom {
            Symptom::NonFinite { particle } => format!("particle {particle} has a non-finite position or velocity"),
            Symptom::Overlap { i, j, delta } => format!("particles {i} and {j} overlap by {delta:.3e} m"),
            Symptom::Runaway { rms_speed, growth } => {
                format!(
                    "the rms speed ran away to {rms_speed:.3e} m/s (kinetic energy x{growth:.3e} since the last check)"
                )
            }
        };
        write!(f, "unstable at step {}: {what}; likely cause: {}", self.step, self.cause)
    }
}

/// The watchdog of one phase.
#[derive(Clone, Debug)]
pub struct Watchdog {
    /// Thresholds.
    pub params: WatchdogParams,
    r_min: Real,
    v_p: Real,
    bound: TimeStepBound,
    last_ke: Option<Real>,
    growing: u32,
    checks: u64,
}

impl Watchdog {
    /// A watchdog for a system whose smallest radius is `r_min` (m) and whose time-step
    /// bound is `bound`.
    pub fn new(params: WatchdogParams, r_min: Real, bound: TimeStepBound) -> Self {
        Watchdog { params, r_min, v_p: bound.p_wave_speed_m_per_s, bound, last_ke: None, growing: 0, checks: 0 }
    }

    /// The absolute thresholds: the largest overlap (m) and the largest rms speed (m/s)
    /// allowed (the GPU backend checks them at every record).
    pub fn limits(&self) -> (Real, Real) {
        (self.params.max_overlap_over_r_min * self.r_min, self.params.max_rms_speed_over_p_wave * self.v_p)
    }

    /// Counts a check as passed without doing it: for a state that comes from elsewhere
    /// (the GPU backend checks on the device and asks the CPU's watchdog only to name the
    /// symptom), so that the first check here is not taken for the phase's first.
    pub fn mark_checked(&mut self) {
        self.checks += 1;
    }

    /// True when a check is due after `steps_done` steps of the phase.
    pub fn due(&self, steps_done: u64) -> bool {
        self.params.check_every > 0 && steps_done % self.params.check_every == 0
    }

    /// Checks the system; Err names the symptom and the likely cause.
    pub fn check(&mut self, s: &System) -> Result<(), Instability> {
        self.checks += 1;
        let p = &s.particles;
        let symptom = (|| {
            if let Some(k) = (0..p.len()).find(|&k| p.active[k] && !(p.pos[k].is_finite() && p.vel[k].is_finite())) {
                return Some(Symptom::NonFinite { particle: k });
            }
            let limit = self.params.max_overlap_over_r_min * self.r_min;
            for pr in &s.neighbors.pairs {
                let (i, j) = (pr.i as usize, pr.j as usize);
                let delta = p.radius[i] + p.radius[j] - (p.pos[i] - p.pos[j]).norm();
                if delta > limit {
                    return Some(Symptom::Overlap { i, j, delta });
                }
            }
            let (mut ke, mut v2, mut n) = (0.0, 0.0, 0usize);
            for k in 0..p.len() {
                if p.active[k] && p.motion[k] == Motion::Dynamic && p.group[k] == Group::Material {
                    ke += 0.5 * p.mass[k] * p.vel[k].norm2();
                    v2 += p.vel[k].norm2();
                    n += 1;
                }
            }
            let rms = if n > 0 { (v2 / n as Real).sqrt() } else { 0.0 };
            let growth = match self.last_ke {
                Some(k0) if k0 > 0.0 => ke / k0,
                _ => 1.0,
            };
            self.last_ke = Some(ke);
            self.growing = if growth > 10.0 { self.growing + 1 } else { 0 };
            if rms > self.params.max_rms_speed_over_p_wave * self.v_p || (self.growing >= 5 && rms > 10.0) {
                return Some(Symptom::Runaway { rms_speed: rms, growth });
            }
            None
        })();
        match symptom {
            None => Ok(()),
            Some(symptom) => {
                let validity_limit = self.is_validity_limit(s, &symptom);
                let cause = self.cause(s, validity_limit);
                Err(Instability { symptom, step: s.step, cause, validity_limit })
            }
        }
    }

    /// An overlap symptom in a quiet system with the time step below its bound, after the
    /// phase's first check (see [`Instability::validity_limit`]).
    fn is_validity_limit(&self, s: &System, symptom: &Symptom) -> bool {
        if !matches!(symptom, Symptom::Overlap { .. }) || s.params.dt > self.bound.tau_max_s || self.checks <= 1 {
            return false;
        }
        let p = &s.particles;
        let v2: Real = (0..p.len())
            .filter(|&k| p.active[k] && p.motion[k] == Motion::Dynamic && p.group[k] == Group::Material)
            .map(|k| p.vel[k].norm2())
            .fold(0.0, Real::max);
        v2.sqrt() < 0.01 * self.v_p
    }

    fn cause(&self, s: &System, validity_limit: bool) -> String {
        let dt = s.params.dt;
        if validity_limit {
            format!(
                "not a numerical blow-up (tau = {dt:.4e} s is below the bound {:.4e} s and every particle moves slower \
                 than 1 % of the P-wave speed): the load is carried by so few contacts that their overlap left the \
                 range the linear contact law is meant for (watchdog.max_overlap_over_r_min = {}); typically a \
                 particle standing proud of the loaded surface. Raise the limit knowingly, or stop the test earlier",
                self.bound.tau_max_s, self.params.max_overlap_over_r_min
            )
        } else if dt > self.bound.tau_max_s {
            format!(
                "time step above the bound: tau = {dt:.4e} s > {:.4e} s ({})",
                self.bound.tau_max_s,
                self.bound.explain()
            )
        } else if self.checks == 1 {
            "particles created overlapping (or placed into overlap from outside) at the start of the phase".to_string()
        } else {
            format!(
                "stiffness too high for the time step: tau = {dt:.4e} s is below the bound {:.4e} s computed from k_max = {:.4e} N/m; \
                 check for a stiffness or a radius that the bound does not see",
                self.bound.tau_max_s, self.bound.k_max_n_per_m
            )
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::physics::law::{ContactParams, RotationRule};
    use crate::physics::math::Vec2;
    use crate::physics::particles::{ParticleSpec, Particles};
    use crate::physics::system::SimParams;

    fn two(overlap: Real, dt: Real) -> System {
        two_with(overlap, dt, 0.0)
    }

    fn two_with(overlap: Real, dt: Real, d_crit: Real) -> System {
        let r = 10e-6;
        let specs = [
            ParticleSpec::material(Vec2::ZERO, r, 2630.0),
            ParticleSpec::material(Vec2::new(2.0 * r - overlap, 0.0), r, 2630.0),
        ];
        let law = ContactParams {
            k_r: 1.28e6,
            k_a: 1.28e6,
            k_t: 0.0,
            d_crit,
            mu: 0.0,
            rotation: RotationRule::KeepNorm as u32,
            _pad: 0,
        };
        let p = SimParams { material: law, wall: law, gravity: Vec2::ZERO, dt, skin: 2e-6 };
        System::new(Particles::from_specs(&specs), p).unwrap()
    }

    fn dog() -> Watchdog {
        let b = TimeStepBound::new(10e-6, 2630.0, 1.28e6);
        Watchdog::new(
            WatchdogParams { check_every: 100, max_overlap_over_r_min: 0.5, max_rms_speed_over_p_wave: 0.05 },
            10e-6,
            b,
        )
    }

    /// A pair created overlapping by 0.6 R_min is flagged at the first check, with the
    /// "created overlapping" cause.
    #[test]
    fn overlap_at_start_is_flagged_as_created_overlapping() {
        let s = two(6e-6, 5e-10);
        let e = dog().check(&s).unwrap_err();
        assert!(matches!(e.symptom, Symptom::Overlap { .. }));
        assert!(e.to_string().contains("created overlapping"), "{e}");
        assert!(!e.validity_limit);
    }

    /// An overlap beyond the limit that develops in a quiet system (both particles at
    /// rest, tau below the bound, after a passing first check) is the contact law's
    /// validity limit, not a blow-up; the same state with tau above the bound is not.
    #[test]
    fn quiet_overlap_after_the_first_check_is_a_validity_limit() {
        for (dt, expected) in [(5e-10, true), (1e-7, false)] {
            let mut s = two(1e-8, dt);
            let mut w = dog();
            w.check(&s).unwrap();
            s.particles.pos[1].x = 2.0 * 10e-6 - 6e-6;
            let e = w.check(&s).unwrap_err();
            assert!(matches!(e.symptom, Symptom::Overlap { .. }));
            assert_eq!(e.validity_limit, expected, "dt {dt}: {e}");
            assert_eq!(e.cause.contains("not a numerical blow-up"), expected, "{e}");
        }
    }

    /// A NaN velocity is flagged.
    #[test]
    fn nan_is_flagged() {
        let mut s = two(0.0, 5e-10);
        s.particles.vel[1].x = Real::NAN;
        assert!(matches!(dog().check(&s).unwrap_err().symptom, Symptom::NonFinite { particle: 1 }));
    }

    /// A bonded pair at 6x the bound diverges (the pair limit is 5.1x: the amplitude
    /// grows by ~2.2 per step) and is caught at the first checks, naming the time step as
    /// the cause.
    #[test]
    fn divergence_above_the_bound_is_caught_and_blamed_on_the_time_step() {
        let b = TimeStepBound::new(10e-6, 2630.0, 1.28e6);
        let mut s = two_with(0.1e-6, 6.0 * b.tau_max_s, 9e-6);
        assert_eq!(s.form_bonds().unwrap(), 1);
        let mut w = dog();
        let mut caught = None;
        for k in 1..=5000u64 {
            s.step().unwrap();
            if w.due(k) {
                if let Err(e) = w.check(&s) {
                    caught = Some((k, e));
                    break;
                }
            }
        }
        let (k, e) = caught.expect("must be caught");
        assert!(k <= 300, "caught only at step {k}");
        assert!(e.cause.contains("time step above the bound"), "{e}");
        assert!(!e.validity_limit);
    }

    /// A quiet system passes.
    #[test]
    fn quiet_system_passes() {
        let mut s = two(1e-8, 5e-10);
        let mut w = dog();
        for _ in 0..3 {
            s.run(100).unwrap();
            w.check(&s).unwrap();
        }
    }
}
