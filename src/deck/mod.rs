//! Decks: the TOML description of a run (`version = 1`), presets, `--set` overrides and
//! validation.
//!
//! Every key carries its unit in its name (`r_min_m`, `k_r_n_per_m`, ...) or is a
//! dimensionless ratio named as such (`k_t_over_k_r`). Unknown keys are refused
//! (`deny_unknown_fields`); every section and key has a default, the paper preset's value,
//! so a deck only needs the keys it changes. [`Deck::validate`] refuses bad values before
//! any work, naming the key, the value and the allowed range.

pub mod args;
pub mod error;
pub mod presets;
pub mod validate;

use crate::physics::damping::{Damping, DampingModel};
use crate::physics::law::{ContactParams, RotationRule};
use crate::physics::math::Real;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::fmt;

pub use error::{deserialize_keyed, DeckError};

/// The deck format version this build reads.
pub const DECK_VERSION: u32 = 1;

/// A whole run description.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Deck {
    /// Format version; must be 1.
    pub version: u32,
    /// Particles and box.
    #[serde(default)]
    pub sample: Sample,
    /// Contact and bond law.
    #[serde(default)]
    pub contact: Contact,
    /// Global viscous damping.
    #[serde(default)]
    pub damping: DampingSection,
    /// Gravity.
    #[serde(default)]
    pub gravity: Gravity,
    /// Time step.
    #[serde(default)]
    pub time: Time,
    /// Neighbour search.
    #[serde(default)]
    pub neighbor: Neighbor,
    /// Wall particles.
    #[serde(default)]
    pub walls: Walls,
    /// Packing protocol.
    #[serde(default)]
    pub packing: Packing,
    /// LoadingPhase.
    #[serde(default)]
    pub loading: Loading,
    /// Derived values.
    #[serde(default)]
    pub measure: Measure,
    /// Instability detection.
    #[serde(default)]
    pub watchdog: WatchdogSection,
}

impl Default for Deck {
    fn default() -> Self {
        Deck {
            version: DECK_VERSION,
            sample: Sample::default(),
            contact: Contact::default(),
            damping: DampingSection::default(),
            gravity: Gravity::default(),
            time: Time::default(),
            neighbor: Neighbor::default(),
            walls: Walls::default(),
            packing: Packing::default(),
            loading: Loading::default(),
            measure: Measure::default(),
            watchdog: WatchdogSection::default(),
        }
    }
}

/// `[sample]`: particles and box (docs/model.md §2, §8.1: Table 1).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Sample {
    /// Number of material particles N (default 4000).
    pub n_particles: usize,
    /// Smallest radius R_min (m, default 10e-6).
    pub r_min_m: Real,
    /// Largest radius R_max (m, default 15e-6); radii are uniform in [R_min, R_max].
    pub r_max_m: Real,
    /// Particle density rho (kg/m^3, default 2630).
    pub density_kg_per_m3: Real,
    /// Box width w between the side walls' inner surfaces (m, default 1260e-6).
    pub box_width_m: Real,
    /// Box height h above the bottom wall's inner surface (m, default 2520e-6).
    pub box_height_m: Real,
    /// Out-of-plane thickness t for stresses (m); default the mean diameter R_min + R_max.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub thickness_m: Option<Real>,
    /// Random seed of radii and positions (default 1).
    pub seed: u64,
}

impl Default for Sample {
    fn default() -> Self {
        Sample {
            n_particles: 4000,
            r_min_m: 10.0e-6,
            r_max_m: 15.0e-6,
            density_kg_per_m3: 2630.0,
            box_width_m: 1260.0e-6,
            box_height_m: 2520.0e-6,
            thickness_m: None,
            seed: 1,
        }
    }
}

impl Sample {
    /// The thickness t (m): the configured value or the mean diameter R_min + R_max.
    pub fn thickness(&self) -> Real {
        self.thickness_m.unwrap_or(self.r_min_m + self.r_max_m)
    }
}

/// `[contact]`: the law of docs/model.md §3.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Contact {
    /// Normal stiffness in compression k_r (N/m, default 1.28e6).
    pub k_r_n_per_m: Real,
    /// Normal stiffness of a bond in tension k_a (N/m, default 1.28e6).
    pub k_a_n_per_m: Real,
    /// Tangential stiffness as a fraction of k_r (-, default 1.0).
    pub k_t_over_k_r: Real,
    /// Bond length d_crit as a fraction of R_max (-, default 0.05).
    pub d_crit_over_r_max: Real,
    /// Friction coefficient mu between material particles (-, default 0.1).
    pub mu: Real,
    /// Friction coefficient with wall particles (-); default: the same as `mu`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mu_wall: Option<Real>,
    /// Rotation of the tangential spring: "keep-norm" (default, the paper) or "project"
    /// (LIGGGHTS).
    pub tangential_rotation: RotationRule,
}

impl Default for Contact {
    fn default() -> Self {
        Contact {
            k_r_n_per_m: 1.28e6,
            k_a_n_per_m: 1.28e6,
            k_t_over_k_r: 1.0,
            d_crit_over_r_max: 0.05,
            mu: 0.1,
            mu_wall: None,
            tangential_rotation: RotationRule::KeepNorm,
        }
    }
}

/// `[damping]`: the -c_i v_i term of eq. (1).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DampingSection {
    /// "dimensionless" (default: c_i = gamma sqrt(k_r m_i)), "constant" (c), "radius-proportional" (c_per_radius R_i),
    /// "local" (Cundall's local damping, F_d = -gamma |F| sign(v) per component, [`crate::physics::damping::local_force`]) or "none".
    pub model: DampingModel,
    /// gamma (-, default 0.7), used by "dimensionless" and, as alpha in [0, 1), by "local".
    pub gamma: Real,
    /// c (kg/s, default 0), used by "constant".
    pub c_kg_per_s: Real,
    /// c_per_radius (kg/(s m), default 0), used by "radius-proportional".
    pub c_per_radius_kg_per_s_m: Real,
}

impl Default for DampingSection {
    fn default() -> Self {
        DampingSection { model: DampingModel::Dimensionless, gamma: 0.7, c_kg_per_s: 0.0, c_per_radius_kg_per_s_m: 0.0 }
    }
}

/// `[gravity]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Gravity {
    /// Gravitational acceleration along -y (m/s^2, default 9.81).
    pub g_m_per_s2: Real,
}

impl Default for Gravity {
    fn default() -> Self {
        Gravity { g_m_per_s2: 9.81 }
    }
}

/// `[time]`: the time step (docs/model.md §4).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Time {
    /// Time step tau (s); default `fraction_of_bound` times the bound.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub dt_s: Option<Real>,
    /// Fraction of the bound used when `dt_s` is absent (-, default 0.8).
    pub fraction_of_bound: Real,
}

impl Default for Time {
    fn default() -> Self {
        Time { dt_s: None, fraction_of_bound: crate::physics::timestep::DEFAULT_FRACTION_OF_BOUND }
    }
}

/// `[neighbor]`: the Verlet list (docs/model.md §6).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Neighbor {
    /// Verlet skin as a fraction of R_min (-, default 0.2).
    pub skin_over_r_min: Real,
}

impl Default for Neighbor {
    fn default() -> Self {
        Neighbor { skin_over_r_min: 0.2 }
    }
}

/// `[walls]`: the wall particles (docs/model.md §5).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Walls {
    /// Wall particle radius (m); default R_min.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub radius_m: Option<Real>,
    /// Centre spacing of wall particles in diameters (-, default 1.0: touching).
    pub spacing_over_diameter: Real,
    /// In the unconfined test, how far the bottom and top rows extend beyond each side
    /// of the box, as a fraction of the box width (-, default 0.25).
    pub unconfined_margin_over_width: Real,
}

impl Default for Walls {
    fn default() -> Self {
        Walls { radius_m: None, spacing_over_diameter: 1.0, unconfined_margin_over_width: 0.25 }
    }
}

/// Packing method.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PackingMethod {
    /// Sequential drop-and-roll deposition (geometric), then dynamic settling.
    Deposition,
}

/// Order of the material particles in memory, `packing.particle_order`
/// (src/protocol/order.rs): a relabelling of the same sample, which changes only the
/// order of floating-point sums.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ParticleOrder {
    /// The order of deposition (default; every result made before the key existed).
    #[default]
    Deposition,
    /// Z-order of square cells of side 2 R_max: neighbours close in memory, for wide
    /// samples (1.6x faster steps at 10^6 particles on the CPU, docs/performance.md).
    Morton,
}

impl ParticleOrder {
    /// True for the default, which the resolved deck leaves out (so that the hash of
    /// every deck written before the key existed, and of the study runs stored under it,
    /// stays the same).
    pub fn is_default(&self) -> bool {
        *self == ParticleOrder::Deposition
    }
}

/// `[packing]`: protocol steps 1-3 of docs/model.md §8.2.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Packing {
    /// Method (default "deposition").
    pub method: PackingMethod,
    /// Order of the material particles in memory after deposition: "deposition"
    /// (default) or "morton" (src/protocol/order.rs). Left out of the resolved deck when
    /// it is the default.
    #[serde(skip_serializing_if = "ParticleOrder::is_default")]
    pub particle_order: ParticleOrder,
    /// Most steps of dynamic settling before bonding (default 20000).
    pub settle_max_steps: u64,
    /// Most steps of relaxation after bonding, before compression (default 40000).
    pub post_bond_max_steps: u64,
    /// Settling and relaxation stop once the rms speed of the material particles is below
    /// this (m/s, default 1e-3).
    pub settle_rms_speed_m_per_s: Real,
}

impl Default for Packing {
    fn default() -> Self {
        Packing {
            method: PackingMethod::Deposition,
            particle_order: ParticleOrder::Deposition,
            settle_max_steps: 20000,
            post_bond_max_steps: 40000,
            settle_rms_speed_m_per_s: 1.0e-3,
        }
    }
}

/// Confinement of the compression test (docs/model.md §5).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Confinement {
    /// Side walls stay (the built-in default: the paper's text keeps all boundaries but
    /// the top fixed; the `paper` preset is unconfined, docs/study/README.md).
    Confined,
    /// Side walls are removed after bonding.
    Unconfined,
}

/// The laboratory test the loading phase runs (`loading.test`): how the specimen is cut
/// and loaded, what is recorded and what the results are (`crate::protocol::loading`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum LoadingTest {
    /// Uniaxial compression of the packed rectangle between the bottom row and the top
    /// platen (docs/model.md §8; the default): sigma_c, E.
    #[default]
    Uniaxial,
    /// Diametral compression (Brazilian test; ASTM D4179 / D6175 side crushing) of a disc
    /// cut from the packed assembly before bonding, between two flat platens: the peak
    /// force, the line load F/t and the tensile strength 2F/(pi D t) (docs/model.md §9).
    Diametral,
}

impl LoadingTest {
    /// The deck's word for the test (`"uniaxial"`, `"diametral"`).
    pub fn name(self) -> &'static str {
        match self {
            LoadingTest::Uniaxial => "uniaxial",
            LoadingTest::Diametral => "diametral",
        }
    }

    /// True for the default test, uniaxial compression (which decks and summaries leave
    /// unwritten, so that theirs stay as they were before the other tests).
    pub fn is_uniaxial(&self) -> bool {
        *self == LoadingTest::Uniaxial
    }
}

/// `[loading]`: the loading phase, protocol steps (4)-(5).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Loading {
    /// The test: "uniaxial" (default) or "diametral". Left out of the resolved deck while
    /// it is the default, so a uniaxial deck and its hash read as before the key existed.
    #[serde(skip_serializing_if = "LoadingTest::is_uniaxial")]
    pub test: LoadingTest,
    /// Diametral test: the disc's diameter D (m); default the sample width
    /// `sample.box_width_m`. Refused for the uniaxial test.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub diameter_m: Option<Real>,
    /// "confined" (the built-in default) or "unconfined" (the `paper` preset's: the reading
    /// of the boundary conditions that the paper's figures favour, docs/study/README.md).
    /// The uniaxial test's only: the diametral test's disc always stands free (its side
    /// walls are removed after bonding, whatever this says).
    pub confinement: Confinement,
    /// Top-wall speed |v_top| (m/s, default 0.2: halving it changes sigma_c and E of the
    /// paper preset by about 1 %, docs/rate-study.md).
    pub wall_speed_m_per_s: Real,
    /// LoadingPhase stops at this strain eps_yy (-, default 0.1).
    pub eps_max: Real,
    /// If > 0, compression also stops once the stress has fallen below this fraction of
    /// the highest stress so far: "until the stress has dropped well past the peak"
    /// (docs/model.md §8.2, step 5). 0 runs to eps_max (-, default 0.6).
    pub stop_below_peak_fraction: Real,
    /// Strain over which the stress must stay below `stop_below_peak_fraction` x peak
    /// before compression stops, so a transient dip (a snap after a few bonds break) does
    /// not end the test (-, default 0.002).
    pub stop_window_strain: Real,
    /// A row of stress_strain.csv every this much strain (-, default 1e-4).
    pub record_every_strain: Real,
}

impl Default for Loading {
    fn default() -> Self {
        Loading {
            test: LoadingTest::Uniaxial,
            diameter_m: None,
            confinement: Confinement::Confined,
            wall_speed_m_per_s: 0.2,
            eps_max: 0.1,
            stop_below_peak_fraction: 0.6,
            stop_window_strain: 0.002,
            record_every_strain: 1.0e-4,
        }
    }
}

/// Which stress the derived values (sigma_c, E) use.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum StressSource {
    /// The P&C average stress from contacts (default, docs/model.md §7).
    Contacts,
    /// The top wall's reaction over w t.
    Wall,
}

/// `[measure]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Measure {
    /// Stress used for sigma_c and E: "contacts" (default) or "wall".
    pub stress_source: StressSource,
}

impl Default for Measure {
    fn default() -> Self {
        Measure { stress_source: StressSource::Contacts }
    }
}

/// `[watchdog]`: instability detection (`crate::physics::watchdog`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WatchdogSection {
    /// Steps between checks; 0 disables the checks (default 100).
    pub check_every_steps: u64,
    /// Largest allowed overlap as a fraction of R_min (-, default 0.5).
    pub max_overlap_over_r_min: Real,
    /// Largest allowed rms speed of the material as a fraction of the P-wave speed of
    /// docs/model.md §4 (-, default 0.05).
    pub max_rms_speed_over_p_wave: Real,
}

impl Default for WatchdogSection {
    fn default() -> Self {
        WatchdogSection { check_every_steps: 100, max_overlap_over_r_min: 0.5, max_rms_speed_over_p_wave: 0.05 }
    }
}

impl Deck {
    /// The instability watchdog of this deck.
    pub fn watchdog(&self) -> crate::physics::watchdog::Watchdog {
        let w = &self.watchdog;
        crate::physics::watchdog::Watchdog::new(
            crate::physics::watchdog::WatchdogParams {
                check_every: w.check_every_steps,
                max_overlap_over_r_min: w.max_overlap_over_r_min,
                max_rms_speed_over_p_wave: w.max_rms_speed_over_p_wave,
            },
            self.sample.r_min_m.min(self.wall_radius()),
            self.time_step_bound(),
        )
    }

    /// Parses a deck from TOML text, applies `--set key=value` overrides, and validates.
    pub fn from_toml_with_overrides(text: &str, overrides: &[String]) -> Result<Deck, DeckError> {
        let mut value: toml::Value = toml::from_str(text).map_err(|e| DeckError::Syntax(e.to_string()))?;
        for o in overrides {
            apply_override(&mut value, o)?;
        }
        let deck: Deck = error::deserialize_keyed(value).map_err(|(path, message)| schema_error(&path, &message))?;
        deck.validate()?;
        Ok(deck)
    }

    /// Parses and validates a deck without overrides.
    pub fn from_toml(text: &str) -> Result<Deck, DeckError> {
        Self::from_toml_with_overrides(text, &[])
    }

    /// The resolved deck as TOML (every key, defaults filled in).
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a deck always serialises")
    }

    /// sha256 of the resolved deck's TOML, hex.
    pub fn hash(&self) -> String {
        let d = Sha256::digest(self.to_toml().as_bytes());
        d.iter().map(|b| format!("{b:02x}")).collect()
    }

    /// The diametral test's disc diameter D (m): `loading.diameter_m`, default the sample
    /// width `sample.box_width_m`.
    pub fn disc_diameter(&self) -> Real {
        self.loading.diameter_m.unwrap_or(self.sample.box_width_m)
    }

    /// Wall particle radius (m): configured or R_min.
    pub fn wall_radius(&self) -> Real {
        self.walls.radius_m.unwrap_or(self.sample.r_min_m)
    }

    /// d_crit (m).
    pub fn d_crit(&self) -> Real {
        self.contact.d_crit_over_r_max * self.sample.r_max_m
    }

    /// k_t (N/m).
    pub fn k_t(&self) -> Real {
        self.contact.k_t_over_k_r * self.contact.k_r_n_per_m
    }

    /// The law between material particles.
    pub fn material_law(&self) -> ContactParams {
        ContactParams {
            k_r: self.contact.k_r_n_per_m,
            k_a: self.contact.k_a_n_per_m,
            k_t: self.k_t(),
            d_crit: self.d_crit(),
            mu: self.contact.mu,
            rotation: self.contact.tangential_rotation as u32,
            _pad: 0,
        }
    }

    /// The law between material and wall particles (never bonded: d_crit = 0).
    pub fn wall_law(&self) -> ContactParams {
        ContactParams { d_crit: 0.0, mu: self.contact.mu_wall.unwrap_or(self.contact.mu), ..self.material_law() }
    }

    /// The damping of the deck.
    pub fn damping(&self) -> Damping {
        Damping {
            model: self.damping.model,
            gamma: self.damping.gamma,
            c_kg_per_s: self.damping.c_kg_per_s,
            c_per_radius: self.damping.c_per_radius_kg_per_s_m,
        }
    }

    /// The time-step bound for this deck (smallest radius over particles and walls,
    /// largest of k_r, k_a, k_t).
    pub fn time_step_bound(&self) -> crate::physics::timestep::TimeStepBound {
        let r_min = self.sample.r_min_m.min(self.wall_radius());
        let k_max = self.contact.k_r_n_per_m.max(self.contact.k_a_n_per_m).max(self.k_t());
        crate::physics::timestep::TimeStepBound::new(r_min, self.sample.density_kg_per_m3, k_max)
    }

    /// The time step to use (s): `dt_s`, or `fraction_of_bound` x the bound.
    pub fn time_step(&self) -> Real {
        self.time.dt_s.unwrap_or(self.time.fraction_of_bound * self.time_step_bound().tau_max_s)
    }

    /// Refuses a time step above the bound unless `allow_unstable` is set.
    pub fn check_time_step(&self, allow_unstable: bool) -> Result<Real, DeckError> {
        let dt = self.time_step();
        let b = self.time_step_bound();
        if dt > b.tau_max_s && !allow_unstable {
            let key = if self.time.dt_s.is_some() { "time.dt_s" } else { "time.fraction_of_bound" };
            return Err(DeckError::UnstableTimeStep {
                key: key.to_string(),
                dt,
                bound: b.tau_max_s,
                explain: b.explain(),
            });
        }
        Ok(dt)
    }
}

/// A run's size before it runs (`bdem check`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepEstimate {
    /// Most settling steps (`packing.settle_max_steps`).
    pub settle_max: u64,
    /// Most post-bonding relaxation steps (`packing.post_bond_max_steps`).
    pub relax_max: u64,
    /// Estimated compression steps, ceil(eps_max h0 / (v dt)).
    pub compression: u64,
    /// Estimated initial sample height h0 (m): the discs' total area over packing
    /// fraction 0.8 in the box width.
    pub h0_m: Real,
    /// Particle-steps of the three phases: N (settle + relax + compression).
    pub particle_steps: Real,
}

/// The packing fraction [`Deck::step_estimate`] assumes.
pub const ESTIMATE_PACKING_FRACTION: Real = 0.8;

impl Deck {
    /// The run's size from the deck alone: h0 ~ N pi E[R^2] / (0.8 W) with E[R^2] =
    /// (R_min^2 + R_min R_max + R_max^2) / 3 (radii uniform on [R_min, R_max]; N
    /// particles, box width W), compression steps ceil(eps_max h0 / (v dt)) (v the wall
    /// speed, dt [`Deck::time_step`]), settling and relaxation at their step caps. An
    /// estimate: the real h0 is measured after packing.
    pub fn step_estimate(&self) -> StepEstimate {
        let s = &self.sample;
        let (r0, r1) = (s.r_min_m, s.r_max_m);
        let area = s.n_particles as Real * std::f64::consts::PI * (r0 * r0 + r0 * r1 + r1 * r1) / 3.0;
        let h0_m = area / (ESTIMATE_PACKING_FRACTION * s.box_width_m);
        let compression =
            (self.loading.eps_max * h0_m / (self.loading.wall_speed_m_per_s * self.time_step())).ceil() as u64;
        let (settle_max, relax_max) = (self.packing.settle_max_steps, self.packing.post_bond_max_steps);
        let particle_steps = (compression + settle_max + relax_max) as Real * s.n_particles as Real;
        StepEstimate { settle_max, relax_max, compression, h0_m, particle_steps }
    }
}

impl fmt::Display for Deck {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.to_toml())
    }
}

/// What to write for a missing key, where there is one obvious value.
fn missing_key_hint(key: &str) -> String {
    match key {
        "version" => format!(" (a deck starts with `version = {}`, the format this bdem reads)", DECK_VERSION),
        _ => String::new(),
    }
}

/// The error for a deck that does not fit the schema: `path` is serde's dotted path of
/// the offending value (`.` for the top level), `message` serde's text, put in the deck's
/// words (no Rust types: "a non-negative integer", "a number", "true or false", ...).
fn schema_error(path: &str, message: &str) -> DeckError {
    let top = path == "." || path.is_empty();
    if let Some(field) = message.strip_prefix("missing field `").and_then(|m| m.strip_suffix('`')) {
        let key = if top { field.to_string() } else { format!("{path}.{field}") };
        let hint = missing_key_hint(&key);
        return DeckError::MissingKey { key, hint };
    }
    // toml's words for a number or a boolean given to a key that takes a name.
    let message = match message {
        "invalid type: unit variant, expected string only" => {
            "invalid type: not a string, expected one of the names this key allows, as a string".to_string()
        }
        m => in_deck_words(m),
    };
    if top {
        return DeckError::TopLevel { message };
    }
    // An integer key with a range says the range, as its range check does, not only
    // "a non-negative integer" (which would let -5 be refused for its sign, then 0).
    let message = match (message.strip_suffix("expected a non-negative integer"), error::integer_allowed(path)) {
        (Some(head), Some(allowed)) => format!("{head}expected {allowed}"),
        _ => message,
    };
    DeckError::Schema { key: path.to_string(), message }
}

/// serde's words for types and fields, in the words of a deck: `expected u64` becomes
/// `expected a non-negative integer`, `f64` "a number", `i64` "an integer", "a boolean"
/// "true or false", `struct X` "a section (a table of keys)", "map" "a table", "sequence"
/// "an array", "field" "key", "variant" "value".
fn in_deck_words(message: &str) -> String {
    const WORDS: &[(&str, &str)] = &[
        ("usize", "a non-negative integer"),
        ("u128", "a non-negative integer"),
        ("u64", "a non-negative integer"),
        ("u32", "a non-negative integer"),
        ("u16", "a non-negative integer"),
        ("u8", "a non-negative integer"),
        ("isize", "an integer"),
        ("i128", "an integer"),
        ("i64", "an integer"),
        ("i32", "an integer"),
        ("i16", "an integer"),
        ("i8", "an integer"),
        ("f64", "a number"),
        ("f32", "a number"),
        ("a boolean", "true or false"),
        ("bool", "true or false"),
        ("a string", "a string"),
        ("String", "a string"),
        ("char", "a single character"),
        ("option", "a value"),
        ("map", "a table"),
        ("sequence", "an array"),
    ];
    let mut out = String::with_capacity(message.len());
    let mut rest = message;
    while !rest.is_empty() {
        // Words inside backquotes or double quotes are the user's text: kept as they are.
        if let Some(q @ ('`' | '"')) = rest.chars().next() {
            let end = rest[1..].find(q).map_or(rest.len(), |k| k + 2);
            out.push_str(&rest[..end]);
            rest = &rest[end..];
            continue;
        }
        let word_start = out.chars().last().is_none_or(|c| !c.is_alphanumeric() && c != '_');
        let hit = word_start
            .then(|| {
                WORDS.iter().find(|(w, _)| {
                    rest.starts_with(w)
                        && rest[w.len()..].chars().next().is_none_or(|c| !c.is_alphanumeric() && c != '_')
                })
            })
            .flatten();
        if let Some((w, plain)) = hit {
            out.push_str(plain);
            rest = &rest[w.len()..];
        } else if let Some(r) = rest.strip_prefix("struct ").filter(|_| word_start) {
            // `struct Sample`: a section.
            let n = r.find(|c: char| !c.is_alphanumeric() && c != '_').unwrap_or(r.len());
            out.push_str("a section (a table of keys)");
            rest = &r[n..];
        } else if let Some(r) = rest.strip_prefix("enum ").filter(|_| word_start) {
            let n = r.find(|c: char| !c.is_alphanumeric() && c != '_').unwrap_or(r.len());
            out.push_str("one of its names (a string)");
            rest = &r[n..];
        } else if let Some(r) = rest.strip_prefix("unknown field ").filter(|_| word_start) {
            out.push_str("unknown key ");
            rest = r;
        } else if let Some(r) = rest.strip_prefix("unknown variant ").filter(|_| word_start) {
            out.push_str("unknown value ");
            rest = r;
        } else {
            let c = rest.chars().next().expect("not empty");
            out.push(c);
            rest = &rest[c.len_utf8()..];
        }
    }
    out
}

/// Applies one `key=value` override to a parsed TOML tree. The value is read as a TOML
/// value (number, boolean, string in quotes, array); a bare word that is not valid TOML
/// is taken as a string (`--set loading.confinement=unconfined`).
pub fn apply_override(root: &mut toml::Value, spec: &str) -> Result<(), DeckError> {
    let (key, raw) = spec
        .split_once('=')
        .ok_or_else(|| DeckError::Override { spec: spec.to_string(), message: "expected key=value".into() })?;
    let key = key.trim();
    let raw = raw.trim();
    if key.is_empty() || key.split('.').any(|p| p.is_empty()) {
        return Err(DeckError::Override { spec: spec.to_string(), message: "empty key".into() });
    }
    let value = match toml::from_str::<toml::Table>(&format!("v = {raw}")) {
        Ok(mut t) => t.remove("v").unwrap_or(toml::Value::String(raw.to_string())),
        Err(_) => toml::Value::String(raw.to_string()),
    };
    let parts: Vec<&str> = key.split('.').collect();
    let mut node = root;
    for (k, part) in parts.iter().enumerate() {
        let table = node.as_table_mut().ok_or_else(|| DeckError::Override {
            spec: spec.to_string(),
            message: format!("`{}` is not a section", parts[..k].join(".")),
        })?;
        if k + 1 == parts.len() {
            table.insert(part.to_string(), value);
            return Ok(());
        }
        node = table.entry(part.to_string()).or_insert_with(|| toml::Value::Table(toml::Table::new()));
    }
    Ok(())
}

#[cfg(test)]
mod tests;
