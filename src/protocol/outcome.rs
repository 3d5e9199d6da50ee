//! What a compression produces: the rows of `stress_strain.csv` ([`Record`]), the steps of
//! each phase ([`PhaseSteps`]), `summary.json` ([`Summary`]) and the whole result
//! ([`RunResult`]). Plain data, written by [`super::loading::LoadingPhase`] and read by
//! the output writers, the study and the Python package.

use crate::deck::{Deck, LoadingTest, StressSource};
use crate::physics::bond::BreakRecord;
use crate::physics::law::BreakMode;
use crate::physics::math::Real;
use crate::physics::measure::CurveProperties;
use crate::physics::system::System;
use crate::physics::timestep::TimeStepBound;
use serde::Serialize;

/// One row of `stress_strain.csv`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Record {
    /// eps_yy = (h0 - h)/h0 (-).
    pub eps_yy: Real,
    /// sigma_yy from contacts, P&C average over the sample (Pa, compression > 0).
    pub sigma_yy_contacts_pa: Real,
    /// sigma_yy from the top wall's reaction, F_y / (w t) (Pa).
    pub sigma_yy_wall_pa: Real,
    /// sigma_yy from the bottom wall's reaction, -F_y / (w t) (Pa, compression > 0): with
    /// the top wall's, the quasi-static indicator [`crate::physics::measure::wall_imbalance`].
    /// NaN in records read from a checkpoint of format 1, which did not keep it.
    pub sigma_yy_bottom_wall_pa: Real,
    /// sigma_xx from contacts (Pa).
    pub sigma_xx_contacts_pa: Real,
    /// sigma_xy from contacts (Pa), symmetrised.
    pub sigma_xy_contacts_pa: Real,
    /// Bonds intact.
    pub bonds_intact: usize,
    /// Bonds broken in tension so far (since bonding).
    pub broken_tension: usize,
    /// Bonds broken in shear so far.
    pub broken_shear: usize,
    /// Kinetic energy of the material particles (J).
    pub kinetic_energy_j: Real,
    /// Step number.
    pub step: u64,
    /// Simulated time (s).
    pub time_s: Real,
}

/// Steps spent in each phase.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct PhaseSteps {
    /// Dynamic settling of the deposited packing.
    pub settle: u64,
    /// Relaxation after bonding.
    pub post_bond: u64,
    /// LoadingPhase.
    pub compression: u64,
}

/// The contents of `summary.json`.
#[derive(Clone, Debug, Serialize)]
pub struct Summary {
    /// bdem version (crate version).
    pub bdem_version: String,
    /// git commit the binary was built from, if known.
    pub git_commit: Option<String>,
    /// sha256 of the resolved deck's TOML.
    pub deck_hash: String,
    /// Seed of radii and positions.
    pub seed: u64,
    /// The laboratory test (`loading.test`); not written for the uniaxial test, so its
    /// summary.json is what it was before the diametral test existed.
    #[serde(skip_serializing_if = "LoadingTest::is_uniaxial")]
    pub test: LoadingTest,
    /// The diametral test's results ([`DiametralResults`]); absent for the uniaxial test.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub diametral: Option<Box<DiametralResults>>,
    /// Young's modulus E (Pa), None when the band had too few points.
    pub youngs_modulus_pa: Option<Real>,
    /// Compressive strength sigma_c (Pa).
    pub sigma_c_pa: Real,
    /// Strain at the peak (-).
    pub eps_at_peak: Real,
    /// True when the maximum is the last point of the curve: the stress was still rising
    /// when compression stopped, so sigma_c is a lower bound on the strength, not a peak
    /// (the confined test of the paper preset does this up to eps = 0.1).
    pub peak_at_end_of_curve: bool,
    /// Which stress sigma_c and E come from ("contacts" or "wall").
    pub stress_source: StressSource,
    /// Points in the E fit band.
    pub e_fit_points: usize,
    /// Intercept of the E line (Pa).
    pub e_fit_intercept_pa: Option<Real>,
    /// E three ways (the band above, the paper's set S over the whole curve, the initial
    /// tangent after seating; [`crate::physics::measure::EForms`]), each with why it is not a
    /// modulus when it is not.
    pub e_forms: crate::physics::measure::EForms,
    /// The quasi-static indicator at the peak, |F_top - F_bottom| / F_top of the walls'
    /// reactions at the record of sigma_c ([`crate::physics::measure::wall_imbalance`], -); None
    /// when the top wall carries no load there. Above
    /// [`crate::physics::measure::QUASI_STATIC_LIMIT`] (0.05) the study report flags the run.
    pub wall_imbalance_at_peak: Option<Real>,
    /// The same from the other stress measure, as a cross-check.
    pub cross_check: CurveProperties,
    /// Time step used (s).
    pub dt_s: Real,
    /// The time-step bound and how it was computed.
    pub dt_bound: TimeStepBound,
    /// dt / bound.
    pub dt_fraction_of_bound: Real,
    /// Top-wall speed (m/s).
    pub wall_speed_m_per_s: Real,
    /// Out-of-plane thickness t (m).
    pub thickness_m: Real,
    /// Inner width w used for stresses (m).
    pub width_m: Real,
    /// h0, the inner height at eps = 0 (m).
    pub h0_m: Real,
    /// 2D packing fraction at eps = 0: sum pi R^2 / (w h0).
    pub packing_fraction: Real,
    /// Material particles.
    pub n_particles: usize,
    /// Wall particles (active at the start of compression).
    pub n_wall_particles: usize,
    /// Bonds formed.
    pub n_bonds_formed: usize,
    /// Bonds broken in tension / shear before compression started (relaxation).
    pub broken_before_loading_tension: usize,
    /// See above.
    pub broken_before_loading_shear: usize,
    /// Bonds broken in tension, in total.
    pub broken_tension: usize,
    /// Bonds broken in shear, in total.
    pub broken_shear: usize,
    /// Bonds intact at the end.
    pub bonds_intact_final: usize,
    /// Strain at the end of the run.
    pub final_eps_yy: Real,
    /// Steps per phase.
    pub steps: PhaseSteps,
    /// Neighbour-list builds.
    pub neighbor_builds: u64,
    /// Intact bonds found missing from the neighbour list at a rebuild (must be 0).
    pub lost_bonds: u64,
    /// The engine that ran the compression: `"cpu"` or `"cuda (<device>)"`.
    pub backend: String,
    /// Why the loading phase ended, every time ([`STOP_EPS_MAX`], [`STOP_SOFTENED`],
    /// [`STOP_VALIDITY_LIMIT`], [`STOP_UNSTABLE`], [`STOP_PAUSED`]); [`Summary::stop_sentence`] says it in
    /// words, with the deck key of the rule.
    pub stop: &'static str,
    /// Set when the run was stopped by the instability watchdog: what it found. The curve
    /// and the numbers are then those of the last state that passed its checks.
    pub stopped_by: Option<String>,
    /// Set when a study run went on from its checkpoint (a study killed while it ran,
    /// `study::runner::start_or_resume`): the compression step it resumed at. The results
    /// are those of the unbroken run; only the wall time counts the last part alone.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub resumed_from_step: Option<u64>,
    /// The full resolved deck.
    pub deck: Deck,
}

/// `stop`: the strain reached `loading.eps_max`.
pub const STOP_EPS_MAX: &str = "eps_max";
/// `stop`: the peak rule, the stress below `loading.stop_below_peak_fraction` of its peak
/// for `loading.stop_window_strain` of strain.
pub const STOP_SOFTENED: &str = "softened";
/// `stop`: the watchdog found the contact law's validity limit (the curve up to the last
/// good record is kept).
pub const STOP_VALIDITY_LIMIT: &str = "validity_limit";
/// `stop`: the watchdog found an instability (the curve up to the last good record kept).
pub const STOP_UNSTABLE: &str = "unstable";
/// `stop`: the outputs of a phase paused before its stop rule ended it (a caller that
/// finishes a phase it advanced only part of the way).
pub const STOP_PAUSED: &str = "paused";

impl Summary {
    /// Why the run stopped, in words with the rule's deck key: "stopped at eps_yy = 0.1000
    /// (loading.eps_max)", "stopped by the peak rule: the stress below 0.6 of its peak for
    /// 0.002 of strain (loading.stop_below_peak_fraction, loading.stop_window_strain)",
    /// "stopped by the watchdog at the contact law's validity limit: ...".
    pub fn stop_sentence(&self) -> String {
        let l = &self.deck.loading;
        match self.stop {
            STOP_EPS_MAX => format!("stopped at eps_yy = {:.4} (loading.eps_max = {})", self.final_eps_yy, l.eps_max),
            STOP_SOFTENED => format!(
                "stopped by the peak rule at eps_yy = {:.4}: the stress stayed below {} of its peak for {} of \
                 strain (loading.stop_below_peak_fraction, loading.stop_window_strain)",
                self.final_eps_yy, l.stop_below_peak_fraction, l.stop_window_strain
            ),
            STOP_VALIDITY_LIMIT => format!(
                "stopped by the watchdog at the contact law's validity limit: {}",
                self.stopped_by.as_deref().unwrap_or("")
            ),
            STOP_PAUSED => format!("paused at eps_yy = {:.4}, before the stop rule ended the test", self.final_eps_yy),
            _ => format!("stopped by the watchdog: {}", self.stopped_by.as_deref().unwrap_or("")),
        }
    }

    /// The lines `bdem run` prints at the end (and the Python package's `str`): the test's
    /// results, the bond counts, the time step, and a note when the peak was the end of the
    /// curve (a lower bound, not a strength).
    pub fn describe(&self) -> Vec<String> {
        let mut lines = Vec::new();
        let bonds = format!(
            "bonds {} formed, {} broken (tension {}, shear {})",
            self.n_bonds_formed,
            self.broken_tension + self.broken_shear,
            self.broken_tension,
            self.broken_shear
        );
        let step = format!(
            "v = {} m/s, dt = {:.4e} s ({:.2} of bound)",
            self.wall_speed_m_per_s, self.dt_s, self.dt_fraction_of_bound
        );
        match &self.diametral {
            None => {
                let e = self.youngs_modulus_pa.map(|e| format!("{:.4} GPa", e / 1e9)).unwrap_or_else(|| "n/a".into());
                lines.push(format!(
                    "sigma_c = {:.4} MPa at eps = {:.4}, E = {e}, {bonds}, {step}",
                    self.sigma_c_pa / 1e6,
                    self.eps_at_peak
                ));
                if self.peak_at_end_of_curve {
                    lines.push(format!(
                        "note: the stress was still rising at eps = {:.4} (the end of the run): sigma_c is a lower \
                         bound, not a peak",
                        self.final_eps_yy
                    ));
                }
            }
            Some(d) => {
                let b = &d.broken_in_loading;
                lines.push(format!(
                    "diametral: F_peak = {:.4e} N ({:.4} N/mm), sigma_t = 2F/(pi D t) = {:.4} MPa at {:.3} um, \
                     D = {:.4e} m, {} particles; {} bonds broken in loading (tension {}, shear {}); {step}",
                    d.peak_force_n,
                    d.line_load_n_per_mm,
                    d.tensile_strength_pa / 1e6,
                    d.displacement_at_peak_m * 1e6,
                    d.diameter_m,
                    d.n_particles_in_disc,
                    b.tension + b.shear,
                    b.tension,
                    b.shear
                ));
                if let Some(m) = d.first_breaks_median_distance_over_radius {
                    lines.push(format!(
                        "first {} breaks: median distance from the loaded diameter {:.3} R",
                        d.first_breaks.len(),
                        m
                    ));
                }
                if d.peak_at_end_of_curve {
                    lines.push(
                        "note: the force was still rising at the end of the run: F_peak and sigma_t are lower bounds"
                            .to_string(),
                    );
                }
            }
        }
        lines.push(self.stop_sentence());
        lines
    }
}

/// One of the first bonds to break while loading.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FirstBreak {
    /// Step of the break.
    pub step: u64,
    /// Platen displacement at the break (m).
    pub displacement_m: Real,
    /// "tension" or "shear".
    pub mode: BreakMode,
    /// Distance of the bond's midpoint from the loaded diameter, |x - x_c| (m).
    pub distance_from_loaded_diameter_m: Real,
    /// The same over the disc's radius D/2 (-).
    pub distance_over_radius: Real,
    /// Height of the midpoint above the disc's centre, y - y_c (m).
    pub height_above_centre_m: Real,
}

/// Bonds broken by mode.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Breaks {
    /// In tension.
    pub tension: usize,
    /// In shear.
    pub shear: usize,
}

/// The diametral test's results: `summary.json`'s `diametral` section.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DiametralResults {
    /// Disc diameter D (m; `loading.diameter_m`, default the box width).
    pub diameter_m: Real,
    /// Out-of-plane thickness t (m).
    pub thickness_m: Real,
    /// Material particles in the disc.
    pub n_particles_in_disc: usize,
    /// Packing fraction of the disc: sum pi R^2 / (pi D^2 / 4) (-).
    pub disc_packing_fraction: Real,
    /// The largest top-platen force F_peak (N; per the slice's thickness t).
    pub peak_force_n: Real,
    /// F_peak / t in N per millimetre of length (ASTM D6175's radial crush strength).
    pub line_load_n_per_mm: Real,
    /// sigma_t = 2 F_peak / (pi D t) (Pa).
    pub tensile_strength_pa: Real,
    /// Platen displacement at the peak (m).
    pub displacement_at_peak_m: Real,
    /// True when the peak is the last record: the force was still rising when the test
    /// ended, so the numbers above are lower bounds.
    pub peak_at_end_of_curve: bool,
    /// The bottom row's force at the peak record (N): equal to F_peak in a quasi-static test.
    pub bottom_force_at_peak_n: Real,
    /// Bonds broken during loading up to the peak record.
    pub broken_at_peak: Breaks,
    /// Bonds broken during loading in all.
    pub broken_in_loading: Breaks,
    /// The first breaks of the loading phase ([`super::loading::diametral::FIRST_BREAKS`] at most), in order.
    pub first_breaks: Vec<FirstBreak>,
    /// Median of their distance from the loaded diameter over the radius (-), None without
    /// breaks.
    pub first_breaks_median_distance_over_radius: Option<Real>,
    /// The band [`super::loading::diametral::FIRST_BREAK_BAND_OVER_RADIUS`] the first breaks are compared with.
    pub first_break_band_over_radius: Real,
}

/// Everything a finished run produced.
pub struct RunResult {
    /// Rows of `stress_strain.csv`.
    pub records: Vec<Record>,
    /// Rows of `breaks.csv`.
    pub breaks: Vec<BreakRecord>,
    /// `summary.json`.
    pub summary: Summary,
    /// The final state.
    pub system: System,
}
