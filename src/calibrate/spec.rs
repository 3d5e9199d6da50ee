//! The calibration file: a base deck, the targets, the free parameters and how to spend
//! the runs. Versioned TOML like the decks and studies (`version = 1`, unknown keys
//! refused with the key, a bad value with the key, the value and what is allowed):
//!
//! ```toml
//! version = 1
//! name = "example"          # the default folder is out/calibrate/NAME
//! realizations = 3          # samples per point; realization r uses sample.seed = seed_base + r - 1
//! seed_base = 1             # at every point (common random numbers)
//! seed = 1                  # seed of the design (the Latin hypercube, the later batches)
//! budget_runs = 60          # runs in all (points x realizations), first batch included
//! first_batch = 8           # points of the Latin hypercube (default (d + 1)(d + 2) / 2 + 2)
//! batch = 4                 # points of each later batch (default d + 2)
//! backend = "cpu"           # cpu | cuda | auto (default auto)
//! threads = 2               # CPU threads in all (default: every core)
//!
//! [base]                    # as in a study file: preset or file, inline deck, sets
//! preset = "paper"
//! set = ["sample.n_particles=1000"]
//!
//! [fixed]                   # a partial deck merged over the base: the micro-parameters held
//! contact.mu = 0.1
//!
//! [[target]]                # a quantity of the run, its value, unit and tolerance
//! quantity = "sigma_c_pa"   # sigma_c_pa | youngs_modulus_pa | youngs_modulus_initial_pa
//! value = 200.0             #   | eps_at_peak | broken_bond_fraction_at_peak
//! unit = "MPa"              # Pa kPa MPa GPa for stresses; "-" or "%" for the others
//! tolerance = 0.05          # relative: |mean - value| <= tolerance * value
//!
//! [[parameter]]             # a free micro-parameter: a real deck key and its bounds
//! name = "d_crit"
//! key = "contact.d_crit_over_r_max"
//! min = 0.01
//! max = 0.07
//! scale = "linear"          # or "log" (min > 0): the surrogate's coordinate is ln x
//! prior = 0.05              # optional: the family's recommended point is the nearest to it
//! ```
//!
//! Each parameter is mapped to the unit interval, u = (x - min) / (max - min) (linear) or
//! u = ln(x / min) / ln(max / min) (log); the design and the surrogate work in u.

use super::curve::TargetCurve;
use super::error::CalibError;
pub use super::quantity::{scalar_quantities, Quantity, Target, MAX_TOLERANCE, QUANTITIES};
use crate::backend::BackendChoice;
use crate::deck::{apply_override, Deck};
use crate::study::spec::{merge, table_get, Base};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The calibration file format version this build reads.
pub const CALIB_VERSION: u32 = 1;

/// The embedded example (`bdem calibrate example`): sigma_c and E targets on
/// 1000-particle samples of the paper preset, d_crit and k_t/k_r free.
pub const EXAMPLE: &str = include_str!("examples/example.toml");

/// Most realizations per point.
pub const MAX_REALIZATIONS: u32 = 100;

/// Most free parameters (the surrogate's quadratic has (d + 1)(d + 2) / 2 terms).
pub const MAX_PARAMETERS: usize = 6;

/// Most runs one calibration may spend.
pub const MAX_BUDGET: usize = 100_000;

/// How a free parameter maps to the unit interval.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Scale {
    /// u = (x - min) / (max - min) (default).
    #[default]
    Linear,
    /// u = ln(x / min) / ln(max / min), min > 0: for a parameter spanning decades.
    Log,
}

impl Scale {
    /// Its name in the calibration file ("linear", "log").
    pub fn name(self) -> &'static str {
        match self {
            Scale::Linear => "linear",
            Scale::Log => "log",
        }
    }
}

/// One free parameter: a real deck key and its bounds.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Parameter {
    /// Short name (lowercase letters, digits, `_`): tables, figures, the surrogate's terms.
    pub name: String,
    /// The deck key it sets (a key that holds a real number, e.g. `contact.mu`).
    pub key: String,
    /// Lower bound (deck units).
    pub min: f64,
    /// Upper bound (deck units, > min).
    pub max: f64,
    /// Linear or log (default linear).
    #[serde(default)]
    pub scale: Scale,
    /// Optional prior value (deck units, within the bounds): with fewer targets than free
    /// parameters the recommended point is the family's nearest to the prior (default:
    /// the middle of the box in u, u = 0.5).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub prior: Option<f64>,
}

impl Parameter {
    /// u in [0, 1] of a value x (deck units).
    pub fn to_unit(&self, x: f64) -> f64 {
        match self.scale {
            Scale::Linear => (x - self.min) / (self.max - self.min),
            Scale::Log => (x / self.min).ln() / (self.max / self.min).ln(),
        }
    }

    /// The value x (deck units) of u in [0, 1]: min + u (max - min), or min (max/min)^u.
    pub fn from_unit(&self, u: f64) -> f64 {
        match self.scale {
            Scale::Linear => self.min + u * (self.max - self.min),
            Scale::Log => self.min * (self.max / self.min).powf(u),
        }
    }

    /// The prior in u (0.5 without one).
    pub fn prior_unit(&self) -> f64 {
        self.prior.map(|p| self.to_unit(p)).unwrap_or(0.5)
    }
}

/// A calibration file, parsed.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CalibSpec {
    /// Format version; must be 1.
    pub version: u32,
    /// Name (letters, digits, `-`, `_`): the default folder out/calibrate/NAME.
    pub name: String,
    /// Free text.
    #[serde(default)]
    pub description: String,
    /// Realizations per point (1..=100, default 3).
    #[serde(default = "default_realizations")]
    pub realizations: u32,
    /// Realization r (1-based) uses sample.seed = seed_base + r - 1 at every point
    /// (default 1).
    #[serde(default = "default_seed")]
    pub seed_base: u64,
    /// Seed of the design: the Latin hypercube and the later batches (default 1).
    #[serde(default = "default_seed")]
    pub seed: u64,
    /// Runs in all (points x realizations, the first batch included).
    pub budget_runs: usize,
    /// Points of the first batch, the Latin hypercube (default (d + 1)(d + 2) / 2 + 2, d the
    /// free parameters: a full quadratic with 2 residual degrees of freedom).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub first_batch: Option<usize>,
    /// Points of each later batch (default d + 2).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub batch: Option<usize>,
    /// Which engine runs the compressions (default auto: CUDA when a device is usable,
    /// else the CPU, quietly; `--backend` overrides).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub backend: Option<BackendChoice>,
    /// CPU threads in all (default: every core); each run single-threaded when there are
    /// as many runs as threads.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub threads: Option<usize>,
    /// The base deck, as a study's `[base]`.
    #[serde(default)]
    pub base: Base,
    /// A partial deck merged over the base: the parameters held fixed.
    #[serde(default, skip_serializing_if = "toml::Table::is_empty")]
    pub fixed: toml::Table,
    /// The targets (at least one, or a `[target_curve]`).
    #[serde(default, rename = "target")]
    pub targets: Vec<Target>,
    /// A measured curve as the target ([`super::curve`]): read when the file is loaded
    /// and appended to `targets` as stresses at strains; the resolved file holds those
    /// targets and no longer the table.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub target_curve: Option<TargetCurve>,
    /// The free parameters (1 ..= 6).
    #[serde(default, rename = "parameter")]
    pub parameters: Vec<Parameter>,
}

fn default_realizations() -> u32 {
    3
}

fn default_seed() -> u64 {
    1
}

fn is_name(s: &str) -> bool {
    let mut c = s.chars();
    matches!(c.next(), Some('a'..='z')) && c.all(|c| matches!(c, 'a'..='z' | '0'..='9' | '_'))
}

/// `{:?}` of an f64: the shortest round-trip form, always a TOML float ("0.05", "1e-7").
fn toml_real(x: f64) -> String {
    format!("{x:?}")
}

impl CalibSpec {
    /// Parses and validates a calibration; `dir` is where a `base.file` is looked up.
    pub fn from_toml(text: &str, origin: &str, dir: Option<&Path>) -> Result<CalibSpec, CalibError> {
        let mut spec: CalibSpec = crate::file_error::parse_keyed(text, origin, "calibration")?;
        if let (Some(f), Some(d)) = (&spec.base.file, dir) {
            if f.is_relative() {
                spec.base.file = Some(d.join(f));
            }
        }
        if let Some(c) = &mut spec.target_curve {
            super::curve::resolve_file(c, dir);
        }
        if let Some(c) = &spec.target_curve {
            if spec.targets.iter().any(|t| t.curve.is_some()) {
                return Err(CalibError::value(
                    "target_curve",
                    "(a table)",
                    "no [target_curve] beside targets read from a curve (a resolved calibration.toml holds the curve's \
                     targets already)",
                ));
            }
            let eps_max = spec.eps_max()?;
            let from_curve = c.targets(eps_max)?;
            spec.targets.extend(from_curve);
        }
        spec.validate()?;
        Ok(spec)
    }

    /// Loads `example` (the embedded example) or a calibration file.
    pub fn load(name_or_path: &str) -> Result<CalibSpec, CalibError> {
        if name_or_path == "example" {
            return CalibSpec::from_toml(EXAMPLE, "calibration:example", None);
        }
        let p = Path::new(name_or_path);
        if !p.exists() {
            return Err(CalibError::value("CALIB", name_or_path, "`example` or the path of a calibration file"));
        }
        let text = std::fs::read_to_string(p).map_err(|e| CalibError::io(p, e))?;
        CalibSpec::from_toml(&text, &p.display().to_string(), p.parent())
    }

    /// The base deck's end of compression, loading.eps_max (with `[fixed]`).
    pub fn eps_max(&self) -> Result<f64, CalibError> {
        Ok(table_get(&self.fixed_table()?, "loading.eps_max").and_then(|x| x.as_float()).unwrap_or(f64::NAN))
    }

    /// Whether a target comes from a measured curve (the calibration then minimises the
    /// misfit and never stops as "unreachable").
    pub fn has_curve(&self) -> bool {
        self.targets.iter().any(|t| t.curve.is_some())
    }

    /// The strains of the stress-at-strain targets (the values the runs must report).
    pub fn strains(&self) -> Vec<f64> {
        self.targets
            .iter()
            .filter_map(|t| (t.quantity == Quantity::StressAtStrainPa).then_some(t.strain).flatten())
            .collect()
    }

    /// Free parameters d.
    pub fn dim(&self) -> usize {
        self.parameters.len()
    }

    /// Points of the first batch: `first_batch`, default (d + 1)(d + 2) / 2 + 2.
    pub fn first_batch_points(&self) -> usize {
        let d = self.dim();
        self.first_batch.unwrap_or((d + 1) * (d + 2) / 2 + 2)
    }

    /// Points of each later batch: `batch`, default d + 2.
    pub fn batch_points(&self) -> usize {
        self.batch.unwrap_or(self.dim() + 2)
    }

    /// The seed of realization r (1-based): seed_base + r - 1, the same at every point.
    pub fn seed_of(&self, r: u32) -> u64 {
        self.seed_base + u64::from(r) - 1
    }

    /// The base deck with `[fixed]` merged, as a full table (every key present).
    pub fn fixed_table(&self) -> Result<toml::Table, CalibError> {
        let mut t = self.base.table()?;
        merge(&mut t, &self.fixed);
        let deck = Deck::from_toml(&toml::to_string(&t).expect("a table serialises"))
            .map_err(|source| CalibError::Deck { context: "the base deck with [fixed]".into(), source })?;
        Ok(toml::from_str(&deck.to_toml()).expect("a resolved deck parses"))
    }

    /// The deck of a point: the fixed table, each free parameter's key set to x_k (deck
    /// units), sample.seed = seed; validated.
    pub fn deck_at(&self, fixed: &toml::Table, x: &[f64], seed: u64) -> Result<Deck, CalibError> {
        let mut v = toml::Value::Table(fixed.clone());
        let ctx = || {
            let at: Vec<String> = self.parameters.iter().zip(x).map(|(p, x)| format!("{} = {x}", p.name)).collect();
            format!("the deck at {}", at.join(", "))
        };
        for (p, &xk) in self.parameters.iter().zip(x) {
            apply_override(&mut v, &format!("{}={}", p.key, toml_real(xk)))
                .map_err(|source| CalibError::Deck { context: ctx(), source })?;
        }
        apply_override(&mut v, &format!("sample.seed={seed}"))
            .map_err(|source| CalibError::Deck { context: ctx(), source })?;
        let text = toml::to_string(&v).expect("a table serialises");
        Deck::from_toml(&text).map_err(|source| CalibError::Deck { context: ctx(), source })
    }

    /// The file with its base deck resolved into `base.deck` and `[fixed]` merged into it
    /// (every key present), so the stored `calibration.toml` of a folder is self-contained.
    pub fn resolved(&self) -> Result<CalibSpec, CalibError> {
        let mut s = self.clone();
        s.base = Base { preset: None, file: None, set: Vec::new(), deck: Some(self.fixed_table()?) };
        s.fixed = toml::Table::new();
        s.target_curve = None;
        Ok(s)
    }

    /// The file as TOML.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a calibration serialises")
    }

    /// Whether `other` is the same calibration: every key equal but `description`,
    /// `backend` and `threads` (where the runs are made does not change them).
    pub fn same_calibration(&self, other: &CalibSpec) -> bool {
        let strip = |s: &CalibSpec| CalibSpec { description: String::new(), backend: None, threads: None, ..s.clone() };
        strip(self) == strip(other)
    }

    /// Checks everything that can be checked without running.
    pub fn validate(&self) -> Result<(), CalibError> {
        fn v(key: impl Into<String>, value: impl Into<String>, allowed: impl Into<String>) -> CalibError {
            CalibError::value(key, value, allowed)
        }
        if self.version != CALIB_VERSION {
            return Err(v("version", self.version.to_string(), CALIB_VERSION.to_string()));
        }
        if self.name.is_empty() || !self.name.chars().all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_') {
            return Err(v("name", &self.name, "a non-empty name of letters, digits, `-` and `_`"));
        }
        if self.realizations == 0 || self.realizations > MAX_REALIZATIONS {
            return Err(v("realizations", self.realizations.to_string(), format!("1..={MAX_REALIZATIONS}")));
        }
        if let Some(0) = self.threads {
            return Err(v("threads", "0", "1 or more (or leave it out: every core)"));
        }
        let fixed = self.fixed_table()?;
        let eps_max = table_get(&fixed, "loading.eps_max").and_then(|x| x.as_float()).unwrap_or(f64::NAN);
        if self.targets.is_empty() {
            return Err(v("target", "(none)", "at least one [[target]] or a [target_curve]"));
        }
        for (k, t) in self.targets.iter().enumerate() {
            let key = |f: &str| format!("target[{k}].{f}");
            if self.targets[..k].iter().any(|o| o.key() == t.key()) {
                return Err(v(key("quantity"), t.key(), "each quantity in one [[target]] only (a strain once)"));
            }
            match (t.quantity, t.strain) {
                (Quantity::StressAtStrainPa, None) => {
                    return Err(v(
                        key("strain"),
                        "(none)",
                        "the strain of the stress, a number in (0, loading.eps_max)",
                    ))
                }
                (Quantity::StressAtStrainPa, Some(e)) if !(e.is_finite() && e > 0.0 && e < eps_max) => {
                    return Err(v(
                        key("strain"),
                        e.to_string(),
                        format!("a strain in (0, {eps_max}), loading.eps_max of the base deck"),
                    ))
                }
                (Quantity::StressAtStrainPa, Some(_)) | (_, None) => {}
                (q, Some(e)) => {
                    return Err(v(
                        key("strain"),
                        e.to_string(),
                        format!("no strain for {} (only for stress_at_strain_pa)", q.key()),
                    ))
                }
            }
            let units = t.quantity.units();
            if !units.iter().any(|u| u.0 == t.unit) {
                let names: Vec<String> = units.iter().map(|u| format!("\"{}\"", u.0)).collect();
                return Err(v(
                    key("unit"),
                    format!("\"{}\"", t.unit),
                    format!("a unit of {}: {}", t.quantity.key(), names.join(", ")),
                ));
            }
            if !(t.value.is_finite() && t.value > 0.0) {
                return Err(v(
                    key("value"),
                    t.value.to_string(),
                    format!("a number > 0 ({} is positive)", t.quantity.key()),
                ));
            }
            if !(t.tolerance.is_finite() && t.tolerance > 0.0 && t.tolerance <= MAX_TOLERANCE) {
                return Err(v(
                    key("tolerance"),
                    t.tolerance.to_string(),
                    format!("a relative tolerance in (0, {MAX_TOLERANCE}]"),
                ));
            }
            if t.quantity == Quantity::BrokenBondFractionAtPeak && t.si_value() * (1.0 - t.tolerance) >= 1.0 {
                return Err(v(
                    key("value"),
                    format!("{} {}", t.value, t.unit),
                    "a fraction of the bonds below 1 (100 %)".to_string(),
                ));
            }
            if t.quantity == Quantity::EpsAtPeak && t.si_value() * (1.0 - t.tolerance) >= eps_max {
                return Err(v(
                    key("value"),
                    format!("{} {}", t.value, t.unit),
                    format!(
                        "a strain at the peak below the compression's end, loading.eps_max = {eps_max} of the base \
                         deck (no run can peak after it)"
                    ),
                ));
            }
        }
        let d = self.dim();
        if d == 0 || d > MAX_PARAMETERS {
            return Err(v("parameter", format!("{d} parameters"), format!("1..={MAX_PARAMETERS} [[parameter]]")));
        }
        for (k, p) in self.parameters.iter().enumerate() {
            let key = |f: &str| format!("parameter[{k}].{f}");
            if !is_name(&p.name) {
                return Err(v(
                    key("name"),
                    &p.name,
                    "a name of lowercase letters, digits and `_`, starting with a letter",
                ));
            }
            if self.parameters[..k].iter().any(|o| o.name == p.name) {
                return Err(v(key("name"), &p.name, "a name no other [[parameter]] has"));
            }
            if self.parameters[..k].iter().any(|o| o.key == p.key) {
                return Err(v(key("key"), &p.key, "a deck key no other [[parameter]] sets"));
            }
            if p.key == "sample.seed" {
                return Err(v(key("key"), &p.key, "any real deck key but sample.seed (the realizations set it)"));
            }
            if !matches!(table_get(&fixed, &p.key), Some(toml::Value::Float(_))) {
                return Err(v(
                    key("key"),
                    &p.key,
                    "a deck key holding a real number (e.g. contact.d_crit_over_r_max, contact.k_t_over_k_r, \
                     contact.mu, contact.k_r_n_per_m)",
                ));
            }
            if table_get(&self.fixed, &p.key).is_some() {
                return Err(v(key("key"), &p.key, "a key that [fixed] does not also set"));
            }
            if !p.min.is_finite() {
                return Err(v(key("min"), p.min.to_string(), "a finite number"));
            }
            if !(p.max.is_finite() && p.max > p.min) {
                return Err(v(key("max"), p.max.to_string(), format!("a finite number above min = {}", p.min)));
            }
            if p.scale == Scale::Log && p.min <= 0.0 {
                return Err(v(key("min"), p.min.to_string(), "a number > 0 with scale = \"log\""));
            }
            if let Some(pr) = p.prior {
                if !(pr >= p.min && pr <= p.max) {
                    return Err(v(key("prior"), pr.to_string(), format!("a value within [{}, {}]", p.min, p.max)));
                }
            }
        }
        // Both corners of the box are decks the engine accepts (every point between is
        // then within the deck's ranges, which are intervals).
        let lo: Vec<f64> = self.parameters.iter().map(|p| p.min).collect();
        let hi: Vec<f64> = self.parameters.iter().map(|p| p.max).collect();
        self.deck_at(&fixed, &lo, self.seed_of(1))?;
        self.deck_at(&fixed, &hi, self.seed_of(1))?;
        let first = self.first_batch_points();
        if first < d + 2 {
            return Err(v(
                "first_batch",
                first.to_string(),
                format!("{} or more (d + 2 for a linear surrogate)", d + 2),
            ));
        }
        if self.batch_points() == 0 {
            return Err(v("batch", "0", "1 or more points"));
        }
        let need = first * self.realizations as usize;
        if self.budget_runs < need || self.budget_runs > MAX_BUDGET {
            return Err(v(
                "budget_runs",
                self.budget_runs.to_string(),
                format!(
                    "{need}..={MAX_BUDGET} (at least the first batch: {first} points x {} realizations)",
                    self.realizations
                ),
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn base() -> String {
        r#"version = 1
name = "t"
budget_runs = 40
realizations = 2
[base]
preset = "small"
[[target]]
quantity = "sigma_c_pa"
value = 100.0
unit = "MPa"
[[parameter]]
name = "d_crit"
key = "contact.d_crit_over_r_max"
min = 0.01
max = 0.07
"#
        .to_string()
    }

    fn err(text: &str) -> String {
        CalibSpec::from_toml(text, "t.toml", None).unwrap_err().to_string()
    }

    /// The example parses, and its defaults are those documented.
    #[test]
    fn example_and_defaults() {
        let e = CalibSpec::load("example").unwrap();
        assert_eq!(e.name, "example");
        assert_eq!(e.dim(), 2);
        let s = CalibSpec::from_toml(&base(), "t", None).unwrap();
        assert_eq!((s.first_batch_points(), s.batch_points()), (5, 3));
        assert_eq!(s.targets[0].tolerance, 0.05);
        assert_eq!(s.targets[0].si_value(), 100e6);
        assert_eq!((s.seed_of(1), s.seed_of(3)), (1, 3));
        let p = &s.parameters[0];
        assert!((p.from_unit(p.to_unit(0.03)) - 0.03).abs() < 1e-15);
        let lg = Parameter { scale: Scale::Log, min: 1e5, max: 1e7, ..p.clone() };
        assert!((lg.to_unit(1e6) - 0.5).abs() < 1e-12 && (lg.from_unit(0.5) - 1e6).abs() < 1e-6);
        let deck = s.deck_at(&s.fixed_table().unwrap(), &[0.03], 7).unwrap();
        assert_eq!((deck.contact.d_crit_over_r_max, deck.sample.seed), (0.03, 7));
    }

    /// Each refusal names the key, the value and what is allowed.
    #[test]
    fn bad_files_are_refused_with_key_value_and_allowed() {
        let b = base();
        let cases: Vec<(String, &str)> = vec![
            (b.replace("version = 1", "version = 2"), "calibration key `version` = 2 is not allowed: 1"),
            (b.replace("budget_runs = 40", "budget_runs = 40\nbudget = 3"), "calibration key `budget`: unknown field `budget`, expected one of `version`, `name`"),
            (b.replace("unit = \"MPa\"", "unit = \"psi\""), "calibration key `target[0].unit` = \"psi\" is not allowed: a unit of sigma_c_pa: \"Pa\", \"kPa\", \"MPa\", \"GPa\""),
            (b.replace("value = 100.0", "value = -5.0"), "calibration key `target[0].value` = -5 is not allowed: a number > 0 (sigma_c_pa is positive)"),
            (b.replace("quantity = \"sigma_c_pa\"", "quantity = \"strength\""), "calibration key `target[0].quantity`: unknown variant `strength`, expected one of `sigma_c_pa`, `youngs_modulus_pa`, `youngs_modulus_initial_pa`, `eps_at_peak`, `broken_bond_fraction_at_peak`, `stress_at_strain_pa`"),
            (b.replace("max = 0.07", "max = 0.005"), "calibration key `parameter[0].max` = 0.005 is not allowed: a finite number above min = 0.01"),
            (b.replace("min = 0.01", "min = 0.0\nscale = \"log\""), "calibration key `parameter[0].min` = 0 is not allowed: a number > 0 with scale = \"log\""),
            (b.replace("contact.d_crit_over_r_max", "contact.d_crit"), "calibration key `parameter[0].key` = contact.d_crit is not allowed: a deck key holding a real number"),
            (b.replace("budget_runs = 40", "budget_runs = 4"), "calibration key `budget_runs` = 4 is not allowed: 10..=100000 (at least the first batch: 5 points x 2 realizations)"),
            (b.replace("value = 100.0\nunit = \"MPa\"", "value = 12.0\nunit = \"%\"").replace("sigma_c_pa", "eps_at_peak"), "calibration key `target[0].value` = 12 % is not allowed: a strain at the peak below the compression's end, loading.eps_max = 0.1"),
            (b.replace("value = 100.0\nunit = \"MPa\"", "value = 120.0\nunit = \"%\"").replace("sigma_c_pa", "broken_bond_fraction_at_peak"), "calibration key `target[0].value` = 120 % is not allowed: a fraction of the bonds below 1 (100 %)"),
            (b.replace("quantity = \"sigma_c_pa\"", "quantity = \"stress_at_strain_pa\""), "calibration key `target[0].strain` = (none) is not allowed: the strain of the stress"),
            (b.replace("quantity = \"sigma_c_pa\"", "quantity = \"stress_at_strain_pa\"\nstrain = 0.2"), "calibration key `target[0].strain` = 0.2 is not allowed: a strain in (0, 0.1), loading.eps_max of the base deck"),
            (b.replace("quantity = \"sigma_c_pa\"", "quantity = \"sigma_c_pa\"\nstrain = 0.01"), "calibration key `target[0].strain` = 0.01 is not allowed: no strain for sigma_c_pa"),
            (b.replace("[base]", "[target_curve]\nfile = \"/nonexistent/lab.csv\"\n[base]"), "calibration key `target_curve.file` = /nonexistent/lab.csv is not allowed: a readable CSV file"),
            (b.replace("min = 0.01", "min = -0.5"), "the deck at d_crit = -0.5: deck key `contact.d_crit_over_r_max` = -0.5 is out of range"),
            (b.replace("[[parameter]]", "[fixed]\ncontact.d_crit_over_r_max = 0.02\n[[parameter]]"), "calibration key `parameter[0].key` = contact.d_crit_over_r_max is not allowed: a key that [fixed] does not also set"),
        ];
        for (text, want) in cases {
            let got = err(&text);
            assert!(got.starts_with(want), "got:  {got}\nwant: {want}");
        }
    }
}
