//! The uniaxial compression test of docs/model.md §8, from a deck to a stress-strain curve.

use super::deposition::{deposit, DepositionBox, DepositionError, Disc};
use super::generate::{draw_radii, sample_rng};
use super::order;
pub use super::outcome::{PhaseSteps, Record, RunResult, Summary};
use crate::boundary::WallLayout;
use crate::deck::{Confinement, Deck, DeckError, StressSource};
use crate::math::{Real, Vec2};
use crate::measure::curve_properties;
use crate::measure::stress;
use crate::particles::{Group, Motion, ParticleSpec, Particles};
use crate::system::{EngineError, SimParams, System};
use crate::watchdog::Watchdog;
use std::f64::consts::PI;

/// Receives progress from long phases (the CLI draws a progress bar with it).
pub trait Observer {
    /// A phase starts; `total` is its step budget (an upper bound).
    fn phase_start(&mut self, _name: &str, _total: u64) {}
    /// `done` steps of the phase are done; `message` is a short status.
    fn progress(&mut self, _done: u64, _message: &str) {}
    /// The phase ended.
    fn phase_end(&mut self, _name: &str, _steps: u64) {}
    /// True once the caller wants the run stopped (Ctrl-C in Python): the preparation
    /// stops at its next progress report with [`RunError::Interrupted`], the CPU's
    /// compression pauses at its next record (resumable, `done` unset) and the CUDA
    /// backend abandons its segment at its next look at the device. Default: never.
    fn stop_requested(&self) -> bool {
        false
    }
}

/// An observer that ignores everything.
pub struct Quiet;
impl Observer for Quiet {}

/// Options of a run that are not part of the deck.
#[derive(Clone, Copy, Debug, Default)]
pub struct RunOptions {
    /// Run even with a time step above the bound (`--allow-unstable-dt`).
    pub allow_unstable_dt: bool,
}

/// Why a run failed.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The deck was refused.
    #[error(transparent)]
    Deck(#[from] DeckError),
    /// The particles could not be placed.
    #[error("packing failed: {0}")]
    Deposition(#[from] DepositionError),
    /// The dynamics failed.
    #[error(transparent)]
    Engine(#[from] EngineError),
    /// The run became unstable; `last_good` is the state at the last record that passed
    /// the checks (compression phase only), saved by the caller. From the CUDA backend
    /// only its curve, breaks and compression step count are those of the last good
    /// record; its particles, pairs, `system.step` and `system.time` are those of the
    /// failing record (the device keeps no earlier snapshot), so it is written out as a
    /// curve but never as a checkpoint to resume from (`crate::run`).
    #[error("{what}")]
    Unstable {
        /// What was detected and the likely cause.
        what: crate::watchdog::Instability,
        /// The last good state of the compression, if the instability happened there.
        last_good: Option<Box<Compression>>,
    },
    /// The GPU backend failed for this sample (a reserve exceeded, or the device); the
    /// message is the error's own (part of this one's, not its `source`).
    #[error("GPU backend: {0}")]
    Gpu(crate::backend::error::CudaError),
    /// The observer asked for the run to stop ([`Observer::stop_requested`]) during a
    /// phase that cannot pause (the preparation, a device segment): nothing of it is kept.
    #[error("interrupted during {phase} at step {step}")]
    Interrupted {
        /// The phase ("settle", "relax", "compression (cuda)").
        phase: String,
        /// Steps of that phase done.
        step: u64,
    },
    /// A checkpoint (or another output written during the run) could not be written.
    #[error("cannot write {path}: {source}")]
    Checkpoint {
        /// The file.
        path: String,
        /// The cause.
        source: std::io::Error,
    },
}

/// A packed, bonded sample ready for compression.
pub struct Prepared {
    /// The system, top wall not yet placed.
    pub system: System,
    /// Wall layout.
    pub walls: WallLayout,
    /// Steps of settling and relaxation.
    pub steps: PhaseSteps,
    /// Bonds formed.
    pub n_bonds: usize,
}

/// Root-mean-square speed of the active material particles (m/s).
pub fn rms_speed(p: &Particles) -> Real {
    let (mut s, mut n) = (0.0, 0usize);
    for i in 0..p.len() {
        if p.active[i] && p.motion[i] == Motion::Dynamic {
            s += p.vel[i].norm2();
            n += 1;
        }
    }
    if n == 0 {
        0.0
    } else {
        (s / n as Real).sqrt()
    }
}

/// Runs dynamics in chunks until the rms speed is below `target` (checked every 500
/// steps, at least one chunk) or `max_steps` are done. Returns the steps taken.
pub fn relax(
    sys: &mut System,
    max_steps: u64,
    target: Real,
    name: &str,
    obs: &mut dyn Observer,
) -> Result<u64, EngineError> {
    relax_watched(sys, max_steps, target, name, obs, None).map_err(|e| match e {
        RunError::Engine(e) => e,
        other => unreachable!("no watchdog, so no other error: {other}"),
    })
}

/// [`relax`] with the instability watchdog checking every few steps.
pub fn relax_watched(
    sys: &mut System,
    max_steps: u64,
    target: Real,
    name: &str,
    obs: &mut dyn Observer,
    mut dog: Option<&mut Watchdog>,
) -> Result<u64, RunError> {
    const CHUNK: u64 = 500;
    obs.phase_start(name, max_steps);
    let mut done = 0;
    while done < max_steps {
        let n = CHUNK.min(max_steps - done);
        for _ in 0..n {
            sys.step()?;
            done += 1;
            if let Some(d) = dog.as_deref_mut() {
                if d.due(done) {
                    d.check(sys).map_err(|what| RunError::Unstable { what, last_good: None })?;
                }
            }
        }
        let v = rms_speed(&sys.particles);
        obs.progress(done, &format!("rms speed {v:.3e} m/s"));
        if obs.stop_requested() {
            return Err(RunError::Interrupted { phase: name.to_string(), step: done });
        }
        if v < target {
            break;
        }
    }
    obs.phase_end(name, done);
    Ok(done)
}

/// The dynamics parameters of a deck (time step checked against the bound).
pub fn sim_params(deck: &Deck, opts: &RunOptions) -> Result<SimParams, DeckError> {
    let dt = deck.check_time_step(opts.allow_unstable_dt)?;
    Ok(SimParams {
        material: deck.material_law(),
        wall: deck.wall_law(),
        gravity: Vec2::new(0.0, -deck.gravity.g_m_per_s2),
        dt,
        skin: deck.neighbor.skin_over_r_min * deck.sample.r_min_m,
    })
}

/// Protocol steps (1)-(3) and the unconfined wall removal: generate, pack, settle, bond,
/// relax.
pub fn prepare(deck: &Deck, opts: &RunOptions, obs: &mut dyn Observer) -> Result<Prepared, RunError> {
    deck.validate()?;
    let params = sim_params(deck, opts)?;
    let s = &deck.sample;
    let rw = deck.wall_radius();
    let margin = match deck.loading.confinement {
        Confinement::Confined => 0.0,
        Confinement::Unconfined => deck.walls.unconfined_margin_over_width * s.box_width_m,
    };
    let walls = WallLayout {
        width: s.box_width_m,
        height: s.box_height_m,
        radius: rw,
        spacing: deck.walls.spacing_over_diameter * 2.0 * rw,
        margin,
    };
    let wall_specs = walls.particles(s.density_kg_per_m3);

    let mut rng = sample_rng(s.seed);
    let radii = draw_radii(&mut rng, s.n_particles, s.r_min_m, s.r_max_m);
    let obstacles: Vec<Disc> =
        wall_specs.iter().filter(|w| w.group != Group::Top).map(|w| Disc { centre: w.pos, radius: w.radius }).collect();
    let bx = DepositionBox { x_min: 0.0, x_max: s.box_width_m, y_floor: -rw, y_ceiling: s.box_height_m };
    obs.phase_start("deposition", s.n_particles as u64);
    let centres = deposit(&radii, &obstacles, &bx, &mut rng)?;
    obs.phase_end("deposition", s.n_particles as u64);
    if obs.stop_requested() {
        return Err(RunError::Interrupted { phase: "deposition".into(), step: s.n_particles as u64 });
    }
    let origin = Vec2::new(bx.x_min, bx.y_floor);
    let (radii, centres) = order::reorder(deck.packing.particle_order, radii, centres, origin, s.r_max_m);

    let mut specs: Vec<ParticleSpec> =
        centres.iter().zip(&radii).map(|(&c, &r)| ParticleSpec::material(c, r, s.density_kg_per_m3)).collect();
    specs.extend(wall_specs);
    let mut sys = System::new(Particles::from_specs(&specs), params)?;
    sys.set_damping(&deck.damping());

    let rms = deck.packing.settle_rms_speed_m_per_s;
    let mut dog = deck.watchdog();
    dog.check(&sys).map_err(|what| RunError::Unstable { what, last_good: None })?;
    let settle = relax_watched(&mut sys, deck.packing.settle_max_steps, rms, "settle", obs, Some(&mut dog))?;
    let n_bonds = sys.form_bonds()?;
    if deck.loading.confinement == Confinement::Unconfined {
        let mut side = sys.particles.group_indices(Group::Left);
        side.extend(sys.particles.group_indices(Group::Right));
        sys.deactivate(&side)?;
    }
    let post_bond = relax_watched(&mut sys, deck.packing.post_bond_max_steps, rms, "relax", obs, Some(&mut dog))?;
    seat_on_bottom(&mut sys)?;
    Ok(Prepared { system: sys, walls, steps: PhaseSteps { settle, post_bond, compression: 0 }, n_bonds })
}

/// Protocol step (3b): the bonded sample, which the bonds have contracted a little away
/// from the walls, is translated rigidly down until its lowest contact with the bottom row
/// closes (gap 0), then its velocities are zeroed and forces refreshed. Gravity would do
/// this given time, but through the viscous damping a fall of 0.1 um takes ~1e7 steps;
/// without it the top wall would first push the whole floating body through the damping,
/// which shows up as a spurious drag stress c_total v / (w t). Returns the distance moved
/// (m).
pub fn seat_on_bottom(sys: &mut System) -> Result<Real, EngineError> {
    let p = &sys.particles;
    let bottom = p.group_indices(Group::Bottom);
    let mut gap = Real::INFINITY;
    for i in 0..p.len() {
        if p.group[i] != Group::Material || !p.active[i] {
            continue;
        }
        for &j in &bottom {
            let dx = p.pos[i].x - p.pos[j].x;
            let rs = p.radius[i] + p.radius[j];
            if dx.abs() < rs && p.pos[i].y > p.pos[j].y {
                gap = gap.min(p.pos[i].y - p.pos[j].y - (rs * rs - dx * dx).sqrt());
            }
        }
    }
    if !(gap.is_finite() && gap > 0.0) {
        return Ok(0.0);
    }
    let p = &mut sys.particles;
    for i in 0..p.len() {
        if p.group[i] == Group::Material && p.active[i] {
            p.pos[i].y -= gap;
            p.vel[i] = Vec2::ZERO;
        }
    }
    sys.rebuild()?;
    sys.refresh_forces();
    Ok(gap)
}

/// Inner height between the bottom and top walls (m).
fn inner_height(sys: &System, top: usize, bottom: usize, rw: Real) -> Real {
    (sys.particles.pos[top].y - rw) - (sys.particles.pos[bottom].y + rw)
}

/// The compression's settings, resolved once from the deck ([`LoadingPlan::of`], at
/// [`Compression::start`] and when a checkpoint is read): what the loop, its records, its
/// stop test and the GPU backend read, so no method of [`Compression`] takes a deck.
#[derive(Clone, Debug)]
pub struct LoadingPlan {
    /// Strain at which compression ends, eps_max (-; deck `loading.eps_max`).
    pub eps_max: Real,
    /// Early stop: the stress below this fraction of the peak (-; 0 = off;
    /// `loading.stop_below_peak_fraction`)...
    pub stop_below_peak_fraction: Real,
    /// ... for this much strain (-; `loading.stop_window_strain`).
    pub stop_window_strain: Real,
    /// Top wall speed (m/s; `loading.wall_speed_m_per_s`).
    pub wall_speed_m_per_s: Real,
    /// Which stress is the curve's sigma_yy (`measure.stress_source`).
    pub stress_source: StressSource,
    /// Out-of-plane thickness of the 2D sample (m; [`crate::deck::Sample::thickness`]).
    pub thickness_m: Real,
    /// The compression phase's watchdog as it starts ([`Compression::watchdog`] is the
    /// running one; a compression read from a checkpoint starts from this).
    pub watchdog: Watchdog,
    /// The deck it was resolved from: the run's record (its hash, seed, time-step bound and
    /// the whole deck go into the summary).
    pub deck: Deck,
}

impl LoadingPlan {
    /// The settings of `deck`'s compression phase.
    pub fn of(deck: &Deck) -> LoadingPlan {
        LoadingPlan {
            eps_max: deck.loading.eps_max,
            stop_below_peak_fraction: deck.loading.stop_below_peak_fraction,
            stop_window_strain: deck.loading.stop_window_strain,
            wall_speed_m_per_s: deck.loading.wall_speed_m_per_s,
            stress_source: deck.measure.stress_source,
            thickness_m: deck.sample.thickness(),
            watchdog: deck.watchdog(),
            deck: deck.clone(),
        }
    }
}

/// The compression phase in progress: the system and every piece of bookkeeping the loop
/// needs, so that it can be checkpointed and resumed exactly ([`crate::checkpoint`]), and
/// its settings ([`LoadingPlan`]).
#[derive(Clone, Debug)]
pub struct Compression {
    /// The settings, resolved from the deck once.
    pub plan: LoadingPlan,
    /// The system.
    pub system: System,
    /// Wall layout.
    pub walls: WallLayout,
    /// Steps per phase (compression counts up as it runs).
    pub steps: PhaseSteps,
    /// Bonds formed.
    pub n_bonds: usize,
    /// Bonds broken in tension / shear before compression.
    pub broken_before: (usize, usize),
    /// Sum of pi R^2 over the material particles (m^2).
    pub area: Real,
    /// Inner height at eps = 0 (m).
    pub h0: Real,
    /// Steps between records.
    pub interval: u64,
    /// One top-wall particle and one bottom-wall particle (their y gives h).
    pub top: usize,
    /// See `top`.
    pub bottom: usize,
    /// Rows of stress_strain.csv so far.
    pub records: Vec<Record>,
    /// Highest stress so far (Pa) among the records with the top row in contact
    /// (`-inf` before the first).
    pub peak: Real,
    /// Strain since which the stress is below the stop fraction, if it is.
    pub below_since: Option<Real>,
    /// Set once the loop has ended.
    pub done: bool,
    /// The running watchdog of the phase (a copy of the plan's at the start and when read
    /// from a checkpoint; not saved in checkpoints): kept here so that a compression
    /// paused and advanced again, segment after segment, is watched exactly as one that
    /// never paused.
    pub watchdog: Watchdog,
}

/// Inner height of the box at the system's current state (m).
fn height_of(c: &Compression) -> Real {
    inner_height(&c.system, c.top, c.bottom, c.walls.radius)
}

impl Compression {
    /// Protocol step (4): the top row is placed touching the highest particle (eps = 0)
    /// and set moving at the deck's speed; the first record is taken.
    pub fn start(prep: Prepared, deck: &Deck) -> Result<Compression, RunError> {
        let Prepared { system: mut sys, walls, steps, n_bonds } = prep;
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
        let mut c = Compression {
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
        let (w, t) = (self.walls.width, self.plan.thickness_m);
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
    /// ([`crate::measure::seated`]: the top row pushes, sigma_yy_wall > 0, and the bottom
    /// row's load is within [`crate::measure::SEATED_IMBALANCE`] of it): before the wall
    /// has touched, the stress is the sample's residual stress from bonding, which decays
    /// and would otherwise trigger the stop before any loading; while one platen carries
    /// much more than the other, the top is knocking a sample not yet seated (or it has
    /// bounced off the top), a transient that decays as well.
    pub fn should_stop(&mut self) -> bool {
        let last = *self.records.last().expect("start takes the first record");
        let s_now = self.stress_of(&last);
        if crate::measure::seated(last.sigma_yy_wall_pa, last.sigma_yy_bottom_wall_pa) {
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
        after_record: &mut dyn FnMut(&Compression) -> Result<bool, RunError>,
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

    /// [`Compression::run`] without the phase's start and end reports: the CPU engine's
    /// segment ([`super::engine::CpuEngine`]), whose caller reports the phase once.
    pub fn run_records(
        &mut self,
        obs: &mut dyn Observer,
        after_record: &mut dyn FnMut(&Compression) -> Result<bool, RunError>,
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
    /// [`Compression::finish`] with `summary.stopped_by` naming `what`.
    pub fn finish_stopped(self, what: &crate::watchdog::Instability) -> RunResult {
        let mut r = self.finish();
        r.summary.stopped_by = Some(what.to_string());
        r
    }

    /// The outputs of the finished test.
    pub fn finish(self) -> RunResult {
        let Compression { plan, system: sys, walls, steps, n_bonds, broken_before, area, h0, records, .. } = self;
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
        let w = walls.width;
        let n_walls = (0..sys.particles.len())
            .filter(|&i| sys.particles.group[i] != Group::Material && sys.particles.active[i])
            .count();
        let summary = Summary {
            bdem_version: env!("CARGO_PKG_VERSION").to_string(),
            git_commit: option_env!("BDEM_GIT_COMMIT").map(str::to_string).filter(|s| !s.is_empty()),
            deck_hash: deck.hash(),
            seed: deck.sample.seed,
            youngs_modulus_pa: props.youngs_modulus_pa,
            sigma_c_pa: props.sigma_c_pa,
            eps_at_peak: props.eps_at_peak,
            peak_at_end_of_curve: props.peak_index + 1 == records.len(),
            stress_source: deck.measure.stress_source,
            e_fit_points: props.fit_points,
            e_fit_intercept_pa: props.fit_intercept_pa,
            e_forms: props.e_forms,
            wall_imbalance_at_peak: records
                .get(props.peak_index)
                .and_then(|r| crate::measure::wall_imbalance(r.sigma_yy_wall_pa, r.sigma_yy_bottom_wall_pa)),
            cross_check: cross,
            dt_s: dt,
            dt_bound: bound,
            dt_fraction_of_bound: dt / bound.tau_max_s,
            wall_speed_m_per_s: plan.wall_speed_m_per_s,
            thickness_m: plan.thickness_m,
            width_m: w,
            h0_m: h0,
            packing_fraction: area / (w * h0),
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
            stopped_by: None,
            resumed_from_step: None,
            deck: plan.deck.clone(),
        };
        RunResult { records, breaks: sys.bonds.breaks.clone(), summary, system: sys }
    }
}

/// Protocol steps (4)-(5): top wall to the packing, compression at constant speed.
pub fn compress(prep: Prepared, deck: &Deck, obs: &mut dyn Observer) -> Result<RunResult, RunError> {
    let mut c = Compression::start(prep, deck)?;
    c.run(obs, &mut |_| Ok(true))?;
    Ok(c.finish())
}

/// Kinetic energy of the active material particles (J).
fn kinetic_material(sys: &System) -> Real {
    let p = &sys.particles;
    (0..p.len())
        .filter(|&i| p.group[i] == Group::Material && p.active[i])
        .map(|i| 0.5 * p.mass[i] * p.vel[i].norm2())
        .sum()
}

/// Protocol steps (1)-(4): [`prepare`], then [`Compression::start`]: the compression
/// ready to run (what the benchmarks time and the GPU backend takes over).
pub fn start(deck: &Deck, opts: &RunOptions, obs: &mut dyn Observer) -> Result<Compression, RunError> {
    let prep = prepare(deck, opts, obs)?;
    Compression::start(prep, deck)
}

/// The whole test: [`prepare`] then [`compress`].
pub fn run(deck: &Deck, opts: &RunOptions, obs: &mut dyn Observer) -> Result<RunResult, RunError> {
    let prep = prepare(deck, opts, obs)?;
    compress(prep, deck, obs)
}
