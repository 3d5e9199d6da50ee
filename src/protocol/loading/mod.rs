//! The loading phase of any laboratory test: a [`LoadingPhase`] holds the specimen
//! between its platens, moves the top platen at the plan's speed, takes a [`Record`]
//! every `interval` steps and stops by the plan's rules; [`LoadingPlan`] is everything it
//! reads, resolved from the deck once. The tests differ only in data: which length the
//! platen force is spread over (the width w of the uniaxial test, the diameter D of the
//! diametral test), which stress the stop rule follows, and which results are made of the
//! records at the end (the uniaxial test's sigma_c and E, [`crate::physics::measure::curve_properties`];
//! the diametral test's [`diametral::results`]). The CUDA kernels read the same plan
//! (`backend::batch`), so a test that is a platen motion and a force sum runs on every
//! engine unchanged ([`engine::LoadingEngine`]).

pub mod diametral;
pub mod engine;
pub mod state;

use super::error::RunError;
use super::observer::Observer;
pub use super::outcome::{PhaseSteps, Record, RunResult, Summary};
use super::outcome::{STOP_EPS_MAX, STOP_PAUSED, STOP_SOFTENED, STOP_UNSTABLE, STOP_VALIDITY_LIMIT};
use super::specimen::Prepared;
use crate::deck::{Deck, LoadingTest, StressSource};
use crate::physics::math::{Real, Vec2};
use crate::physics::measure::{curve_properties, stress};
use crate::physics::particles::Group;
use crate::physics::system::System;
pub use state::{LoadingPhase, LoadingPlan};
use std::f64::consts::PI;

/// Inner height between the bottom and top walls (m).
fn inner_height(sys: &System, top: usize, bottom: usize, rw: Real) -> Real {
    (sys.particles.pos[top].y - rw) - (sys.particles.pos[bottom].y + rw)
}

/// Inner height of the box at the system's current state (m).
fn height_of(c: &LoadingPhase) -> Real {
    inner_height(&c.system, c.top, c.bottom, c.walls.radius)
}

impl LoadingPhase {
    /// Protocol step (4): the top row is placed touching the highest particle (eps = 0)
    /// and set moving at the deck's speed; the first record is taken.
    pub fn start(prep: Prepared, deck: &Deck) -> Result<LoadingPhase, RunError> {
        let Prepared { system: mut sys, walls, steps, n_bonds, .. } = prep;
        let rw = walls.radius;
        let broken_before = (sys.bonds.broken_tension, sys.bonds.broken_shear);
        let p = &sys.particles;
        let mut y_top = Real::NEG_INFINITY;
        let mut area = 0.0;
        for i in 0..p.len() {
            if p.group[i] == Group::Material && p.active[i] {
                y_top = y_top.max(p.pos[i].y + p.radius[i]);
                area += PI * p.radius[i] * p.radius[i];
            }
        }
        let top = p.group_indices(Group::Top);
        let bottom = p.group_indices(Group::Bottom)[0];
        let speed = deck.loading.wall_speed_m_per_s;
        for &k in &top {
            sys.particles.pos[k].y = y_top + rw;
            sys.particles.vel[k] = Vec2::new(0.0, -speed);
        }
        sys.rebuild()?;
        sys.refresh_forces();
        let h0 = inner_height(&sys, top[0], bottom, rw);
        let interval = ((deck.loading.record_every_strain * h0 / (speed * sys.params.dt)).round() as u64).max(1);
        let plan = LoadingPlan::of(deck);
        let mut c = LoadingPhase {
            watchdog: plan.watchdog.clone(),
            plan,
            system: sys,
            walls,
            steps,
            n_bonds,
            broken_before,
            area,
            h0,
            interval,
            top: top[0],
            bottom,
            records: Vec::new(),
            peak: Real::NEG_INFINITY,
            below_since: None,
            done: false,
        };
        let r = c.record();
        c.records.push(r);
        Ok(c)
    }

    fn stress_of(&self, r: &Record) -> Real {
        match self.plan.stress_source {
            StressSource::Wall => r.sigma_yy_wall_pa,
            StressSource::Contacts => r.sigma_yy_contacts_pa,
        }
    }

    /// The current row of stress_strain.csv.
    pub fn record(&self) -> Record {
        let sys = &self.system;
        let (w, t) = (self.plan.span_m, self.plan.thickness_m);
        let h = height_of(self);
        let st = stress::material_stress(sys, w * h * t);
        Record {
            eps_yy: (self.h0 - h) / self.h0,
            sigma_yy_contacts_pa: st.yy,
            sigma_yy_wall_pa: stress::group_force(sys, Group::Top).y / (w * t),
            // 0 - F_y, not -F_y: an unloaded wall gives +0 as on the device (whose sum starts at 0).
            sigma_yy_bottom_wall_pa: (0.0 - stress::group_force(sys, Group::Bottom).y) / (w * t),
            sigma_xx_contacts_pa: st.xx,
            sigma_xy_contacts_pa: st.xy,
            bonds_intact: sys.bonds.intact(),
            broken_tension: sys.bonds.broken_tension,
            broken_shear: sys.bonds.broken_shear,
            kinetic_energy_j: kinetic_material(sys),
            step: sys.step,
            time_s: sys.time,
        }
    }

    /// The test at the top of the compression loop, after each record: updates the peak
    /// with the last record and tells whether compression is over (eps_yy >= eps_max, or
    /// the stress has stayed below `stop_below_peak_fraction` x peak for
    /// `stop_window_strain` of strain). The GPU backend applies the same comparisons on
    /// the device (kernels/reduce.cuh).
    ///
    /// The peak counts only records at which both platens carry the sample
    /// ([`crate::physics::measure::seated`]: the top row pushes, sigma_yy_wall > 0, and the bottom
    /// row's load is within [`crate::physics::measure::SEATED_IMBALANCE`] of it): before the wall
    /// has touched, the stress is the sample's residual stress from bonding, which decays
    /// and would otherwise trigger the stop before any loading; while one platen carries
    /// much more than the other, the top is knocking a sample not yet seated (or it has
    /// bounced off the top), a transient that decays as well.
    pub fn should_stop(&mut self) -> bool {
        let last = *self.records.last().expect("start takes the first record");
        let s_now = self.stress_of(&last);
        if crate::physics::measure::seated(last.sigma_yy_wall_pa, last.sigma_yy_bottom_wall_pa) {
            self.peak = self.peak.max(s_now);
        }
        if last.eps_yy >= self.plan.eps_max {
            return true;
        }
        let f = self.plan.stop_below_peak_fraction;
        if f > 0.0 && self.peak > 0.0 && s_now < f * self.peak {
            let since = *self.below_since.get_or_insert(last.eps_yy);
            if last.eps_yy - since >= self.plan.stop_window_strain {
                return true;
            }
        } else {
            self.below_since = None;
        }
        false
    }

    /// Inner height of the box now (m).
    pub fn height(&self) -> Real {
        height_of(self)
    }

    /// Step count budget of the phase (an estimate for progress bars).
    pub fn total_estimate(&self) -> u64 {
        (self.plan.eps_max * self.h0 / (self.plan.wall_speed_m_per_s * self.system.params.dt)).ceil() as u64
    }

    /// Protocol step (5): compresses until eps_max or the early stop, taking a record
    /// every `interval` steps. After each record, `after_record` is called (it writes
    /// checkpoints); if it returns false the loop pauses there (as a killed run would),
    /// leaving `done` unset, and can be resumed by calling `run` again. It also pauses so
    /// when the observer asks for a stop ([`Observer::stop_requested`]).
    pub fn run(
        &mut self,
        obs: &mut dyn Observer,
        after_record: &mut dyn FnMut(&LoadingPhase) -> Result<bool, RunError>,
    ) -> Result<(), RunError> {
        obs.phase_start("compression", self.total_estimate());
        self.run_records(obs, after_record)?;
        if self.done {
            obs.phase_end("compression", self.steps.compression);
        } else {
            obs.phase_end("compression (paused)", self.steps.compression);
        }
        Ok(())
    }

    /// [`LoadingPhase::run`] without the phase's start and end reports: the CPU engine's
    /// segment ([`engine::CpuEngine`]), whose caller reports the phase once.
    pub fn run_records(
        &mut self,
        obs: &mut dyn Observer,
        after_record: &mut dyn FnMut(&LoadingPhase) -> Result<bool, RunError>,
    ) -> Result<(), RunError> {
        let mut last_good = Box::new(self.clone());
        loop {
            if self.should_stop() {
                break;
            }
            for k in 1..=self.interval {
                self.system.current_strain = (self.h0 - height_of(self)) / self.h0;
                self.system.step()?;
                if self.watchdog.due(self.steps.compression + k) {
                    if let Err(what) = self.watchdog.check(&self.system) {
                        return Err(RunError::Unstable { what, last_good: Some(last_good) });
                    }
                }
            }
            self.steps.compression += self.interval;
            let r = self.record();
            obs.progress(
                self.steps.compression,
                &format!("eps {:.4} sigma_yy {:.3e} Pa", r.eps_yy, self.stress_of(&r)),
            );
            self.records.push(r);
            if self.watchdog.params.check_every > 0 {
                *last_good = self.clone();
            }
            if !after_record(self)? || obs.stop_requested() {
                return Ok(());
            }
        }
        self.done = true;
        Ok(())
    }

    /// The outputs of a compression the watchdog stopped (`self` its last good state):
    /// [`LoadingPhase::finish`] with `summary.stopped_by` naming `what`.
    pub fn finish_stopped(self, what: &crate::physics::watchdog::Instability) -> RunResult {
        let mut r = self.finish();
        r.summary.stopped_by = Some(what.to_string());
        r.summary.stop = if what.validity_limit { STOP_VALIDITY_LIMIT } else { STOP_UNSTABLE };
        r
    }

    /// The outputs of the finished test.
    pub fn finish(self) -> RunResult {
        let LoadingPhase {
            plan,
            system: sys,
            walls,
            steps,
            n_bonds,
            broken_before,
            area,
            h0,
            records,
            bottom,
            done,
            ..
        } = self;
        let deck = &plan.deck;
        let use_wall = plan.stress_source == StressSource::Wall;
        let eps: Vec<Real> = records.iter().map(|r| r.eps_yy).collect();
        let s_c: Vec<Real> = records.iter().map(|r| r.sigma_yy_contacts_pa).collect();
        let s_w: Vec<Real> = records.iter().map(|r| r.sigma_yy_wall_pa).collect();
        let (main, other) = if use_wall { (&s_w, &s_c) } else { (&s_c, &s_w) };
        let props = curve_properties(&eps, main).expect("at least one record");
        let cross = curve_properties(&eps, other).expect("at least one record");
        let bound = deck.time_step_bound();
        let dt = sys.params.dt;
        let w = plan.span_m;
        let diametral = match plan.test {
            LoadingTest::Uniaxial => None,
            LoadingTest::Diametral => {
                let p = &sys.particles;
                let bottom_surface = p.pos[bottom].y + walls.radius;
                let disc = diametral::Disc {
                    x_axis: 0.5 * walls.width,
                    y_centre: bottom_surface + 0.5 * w,
                    diameter: w,
                    thickness: plan.thickness_m,
                    n_particles: (0..p.len()).filter(|&i| p.group[i] == Group::Material && p.active[i]).count(),
                    area,
                };
                let before = broken_before.0 + broken_before.1;
                Some(Box::new(diametral::results(&disc, &records, &sys.bonds.breaks, before, h0)))
            }
        };
        let packing_area = match plan.test {
            LoadingTest::Uniaxial => w * h0,
            LoadingTest::Diametral => 0.25 * PI * w * w,
        };
        let n_walls = (0..sys.particles.len())
            .filter(|&i| sys.particles.group[i] != Group::Material && sys.particles.active[i])
            .count();
        let summary = Summary {
            bdem_version: env!("CARGO_PKG_VERSION").to_string(),
            git_commit: option_env!("BDEM_GIT_COMMIT").map(str::to_string).filter(|s| !s.is_empty()),
            deck_hash: deck.hash(),
            seed: deck.sample.seed,
            test: plan.test,
            diametral,
            youngs_modulus_pa: props.youngs_modulus_pa,
            sigma_c_pa: props.sigma_c_pa,
            eps_at_peak: props.eps_at_peak,
            peak_at_end_of_curve: props.peak_index + 1 == records.len(),
            stress_source: plan.stress_source,
            e_fit_points: props.fit_points,
            e_fit_intercept_pa: props.fit_intercept_pa,
            e_forms: props.e_forms,
            wall_imbalance_at_peak: records
                .get(props.peak_index)
                .and_then(|r| crate::physics::measure::wall_imbalance(r.sigma_yy_wall_pa, r.sigma_yy_bottom_wall_pa)),
            cross_check: cross,
            dt_s: dt,
            dt_bound: bound,
            dt_fraction_of_bound: dt / bound.tau_max_s,
            wall_speed_m_per_s: plan.wall_speed_m_per_s,
            thickness_m: plan.thickness_m,
            width_m: w,
            h0_m: h0,
            packing_fraction: area / packing_area,
            n_particles: deck.sample.n_particles,
            n_wall_particles: n_walls,
            n_bonds_formed: n_bonds,
            broken_before_loading_tension: broken_before.0,
            broken_before_loading_shear: broken_before.1,
            broken_tension: sys.bonds.broken_tension,
            broken_shear: sys.bonds.broken_shear,
            bonds_intact_final: sys.bonds.intact(),
            final_eps_yy: records.last().map(|r| r.eps_yy).unwrap_or(0.0),
            steps,
            neighbor_builds: sys.neighbors.builds,
            lost_bonds: sys.neighbors.lost_bonds,
            backend: "cpu".to_string(),
            stop: match (records.last().is_some_and(|r| r.eps_yy >= plan.eps_max), done) {
                (true, _) => STOP_EPS_MAX,
                (false, true) => STOP_SOFTENED,
                (false, false) => STOP_PAUSED,
            },
            stopped_by: None,
            resumed_from_step: None,
            deck: plan.deck.clone(),
        };
        RunResult { records, breaks: sys.bonds.breaks.clone(), summary, system: sys }
    }
}

/// Kinetic energy of the active material particles (J).
fn kinetic_material(sys: &System) -> Real {
    let p = &sys.particles;
    (0..p.len())
        .filter(|&i| p.group[i] == Group::Material && p.active[i])
        .map(|i| 0.5 * p.mass[i] * p.vel[i].norm2())
        .sum()
}
