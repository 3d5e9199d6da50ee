//! The data of a loading phase, apart from its methods (in [`super`]): its settings
//! resolved from the deck ([`LoadingPlan`]) and its state ([`LoadingPhase`]). A leaf of
//! the protocol, so that [`crate::protocol::RunError`] can carry a phase's last good state
//! and the phase's methods return that error without a module cycle.

use crate::deck::{Deck, LoadingTest, StressSource};
use crate::physics::boundary::WallLayout;
use crate::physics::math::Real;
use crate::physics::system::System;
use crate::physics::watchdog::Watchdog;
use crate::protocol::outcome::{PhaseSteps, Record};

/// The loading phase's settings, resolved once from the deck ([`LoadingPlan::of`], at
/// [`LoadingPhase::start`] and when a checkpoint is read): what the loop, its records, its
/// stop test and the GPU backend read, so no method of [`LoadingPhase`] takes a deck.
#[derive(Clone, Debug)]
pub struct LoadingPlan {
    /// The test (`loading.test`): which results [`LoadingPhase::finish`] makes.
    pub test: LoadingTest,
    /// The length the platen forces are spread over in the records' stress columns, F / (L t)
    /// (m): the width w of the uniaxial test (`sample.box_width_m`), the disc diameter D of
    /// the diametral test (`loading.diameter_m`), whose records' `sigma_yy_wall_pa` is then
    /// F / (D t) = pi/2 x the tensile strength measure 2F / (pi D t).
    pub span_m: Real,
    /// Strain at which compression ends, eps_max (-; deck `loading.eps_max`).
    pub eps_max: Real,
    /// Early stop: the stress below this fraction of the peak (-; 0 = off;
    /// `loading.stop_below_peak_fraction`)...
    pub stop_below_peak_fraction: Real,
    /// ... for this much strain (-; `loading.stop_window_strain`).
    pub stop_window_strain: Real,
    /// Top wall speed (m/s; `loading.wall_speed_m_per_s`).
    pub wall_speed_m_per_s: Real,
    /// Which stress is the curve's sigma_yy (`measure.stress_source`; the diametral test's
    /// is always the top platen's force, `Wall`).
    pub stress_source: StressSource,
    /// Out-of-plane thickness of the 2D sample (m; [`crate::deck::Sample::thickness`]).
    pub thickness_m: Real,
    /// The compression phase's watchdog as it starts ([`LoadingPhase::watchdog`] is the
    /// running one; a compression read from a checkpoint starts from this).
    pub watchdog: Watchdog,
    /// The deck it was resolved from: the run's record (its hash, seed, time-step bound and
    /// the whole deck go into the summary).
    pub deck: Deck,
}

impl LoadingPlan {
    /// The settings of `deck`'s compression phase.
    pub fn of(deck: &Deck) -> LoadingPlan {
        let (span_m, stress_source) = match deck.loading.test {
            LoadingTest::Uniaxial => (deck.sample.box_width_m, deck.measure.stress_source),
            LoadingTest::Diametral => (deck.disc_diameter(), StressSource::Wall),
        };
        LoadingPlan {
            test: deck.loading.test,
            span_m,
            eps_max: deck.loading.eps_max,
            stop_below_peak_fraction: deck.loading.stop_below_peak_fraction,
            stop_window_strain: deck.loading.stop_window_strain,
            wall_speed_m_per_s: deck.loading.wall_speed_m_per_s,
            stress_source,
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
pub struct LoadingPhase {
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
