//! Study files: a base deck, the axes to vary, the number of realizations, and which
//! figures and regressions to draw; their expansion into runs with deterministic ids and
//! seeds.
//!
//! A study is TOML (`version = 1`, unknown keys refused):
//!
//! ```toml
//! version = 1
//! name = "paper"
//! realizations = 5          # samples per combination (different radii and positions)
//! seed_base = 1             # realization r (1-based) uses sample.seed = seed_base + r - 1
//! e_form = "band"           # which E the claims, the E fits and the figures use: "band"
//!                           # (before the peak, default), "set" (the paper's S over the
//!                           # whole curve) or "initial" (the tangent after seating); a
//!                           # slope that is not positive is never a modulus
//!
//! [base]                    # the deck every run starts from
//! preset = "paper"          # an embedded preset, or `file = "deck.toml"` (relative to the study)
//! set = ["loading.eps_max=0.1"]   # `--set` overrides, applied after `deck`
//! [base.deck]               # optional inline partial deck, merged over the preset or file
//!
//! [[axis]]                  # one per varied parameter, outermost first
//! name = "d_crit"           # short name: run ids, table columns, regression terms
//! key = "contact.d_crit_over_r_max"   # the deck key it sets
//! values = [0.01, 0.03, 0.05, 0.07]
//! label = "d_crit / R_max"  # axis label of the figures
//!
//! [figure2]                 # the sample drawn at some strains (paper Fig. 2)
//! at = { d_crit = 0.05, k_t = 1.0, mu = 0.1 }
//! strains = [0.0, 0.04, 0.07, 0.1]
//!
//! [[figure3]]               # stress-strain curves of one axis, the others fixed
//! name = "fig3a"
//! vary = "d_crit"
//! fixed = { k_t = 1.0, mu = 0.1 }
//!
//! [[figure4]]               # one point per run
//! name = "fig4a"
//! x = "d_crit"
//! y = "sigma_c"             # or "E"
//! color = "k_t"
//! per = "d_crit"            # optional: one panel per value of this axis
//! points = "means"          # optional: one point per combination (default "runs")
//!
//! [regression]              # the headline models: linear response, one list of terms each
//! sigma_c = ["d_crit", "k_t", "mu", "mu^2"]
//! e = ["d_crit", "k_t", "mu"]
//!
//! [[regression.panel]]      # optional: further models, fitted beside the headline ones
//! name = "log-linear"       # unique among the panel's models of its quantity; not "headline"
//! quantity = "sigma_c"      # or "E" ("e" is accepted too)
//! response = "log"          # "linear" (default): y on the terms; "log": ln y on the terms
//! terms = ["ln(d_crit)", "ln(k_t)", "mu", "mu^2"]
//! ```
//!
//! A regression term is an axis name, `name^2`, `ln(name)` (every value of the axis must be
//! positive), or a product of those joined by `*` (`d_crit*k_t`, `k_t*mu^2`, `d_crit*k_t*mu`);
//! the intercept is always included. Every model (the headline ones and the panel's) is
//! fitted on the runs (one observation per run) and on the combination means (the mean
//! over realizations of each combination as one observation), without the censored runs
//! for sigma_c (peak at the end of the curve or stopped at the validity limit: sigma_c is
//! a lower bound there), and the headline sigma_c model also with them
//! ([`crate::study::regression::panel`]).
//!
//! **Common random numbers**: realization r has the same seed in every combination, so
//! combinations are compared on the same samples (the same radii and deposition) and the
//! differences between them are not confounded with sample-to-sample scatter.
//!
//! Run ids are `name=value__name=value__...__rR` with values in Rust's shortest
//! round-trip form (`d_crit=0.05__k_t=1__mu=0.1__r1`); the run index is the position in
//! the expansion (first axis outermost, realization innermost).

mod check;
mod error;
mod run;

pub use error::StudyError;
pub use run::{RunSpec, Shard};

use crate::deck::presets::{preset, PRESETS};
use crate::deck::{apply_override, Deck, DeckError};
use crate::io_error::IoError;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The study file format version this build reads.
pub const STUDY_VERSION: u32 = 1;

/// Most realizations a study may ask for.
pub const MAX_REALIZATIONS: u32 = 10_000;

/// Most runs one study may expand to.
pub const MAX_RUNS: usize = 1_000_000;

/// (name, description, TOML text) of every embedded study.
pub const STUDIES: &[(&str, &str, &str)] = &[(
    "paper",
    "the numerical experiment of docs/model.md §8: 80 combinations of d_crit, k_t/k_r and mu, 5 realizations each \
     (400 runs of the paper preset, 4000 particles)",
    include_str!("../studies/paper.toml"),
)];

/// The TOML text of an embedded study, by name.
pub fn embedded(name: &str) -> Option<&'static str> {
    STUDIES.iter().find(|s| s.0 == name).map(|s| s.2)
}

/// Which of the three E of each run ([`crate::physics::measure::EForms`]) a study analyses.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum EForm {
    /// The band sigma_c/4 < sigma < 3 sigma_c/4 before the peak (bdem's E, default).
    #[default]
    Band,
    /// The same band over the whole curve (the paper's set S read literally).
    Set,
    /// The initial tangent after seating.
    Initial,
}

impl EForm {
    /// True for the default.
    pub fn is_band(&self) -> bool {
        *self == EForm::Band
    }

    /// The name of [`super::eforms::FORMS`].
    pub fn name(&self) -> &'static str {
        match self {
            EForm::Band => "band",
            EForm::Set => "set",
            EForm::Initial => "initial",
        }
    }
}

/// A whole study file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StudySpec {
    /// Format version; must be 1.
    pub version: u32,
    /// Name of the study (default output folder `out/study/<name>`).
    pub name: String,
    /// Free text; not part of the experiment ([`StudySpec::same_experiment`]).
    #[serde(default)]
    pub description: String,
    /// Realizations per combination (1 ..= 10000).
    pub realizations: u32,
    /// Realization r (1-based) uses `sample.seed = seed_base + r - 1` (default 1).
    #[serde(default = "one")]
    pub seed_base: u64,
    /// Which E the claims, the E regression and the figures use ([`EForm`], default
    /// "band"; left out of the resolved study when default, so older folders match).
    #[serde(default, skip_serializing_if = "EForm::is_band")]
    pub e_form: EForm,
    /// The deck every run starts from.
    pub base: Base,
    /// The varied parameters, outermost first (at least one).
    #[serde(rename = "axis")]
    pub axes: Vec<Axis>,
    /// The sample pictures (paper Fig. 2), if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub figure2: Option<Figure2Spec>,
    /// Stress-strain panels (paper Fig. 3).
    #[serde(default, rename = "figure3", skip_serializing_if = "Vec::is_empty")]
    pub figure3: Vec<Figure3Spec>,
    /// Scatter panels (paper Fig. 4).
    #[serde(default, rename = "figure4", skip_serializing_if = "Vec::is_empty")]
    pub figure4: Vec<Figure4Spec>,
    /// The regressions; default: each quantity linear in every axis.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub regression: Option<RegressionSpec>,
}

fn one() -> u64 {
    1
}

/// `[base]`: the deck every run starts from: `preset` or `file` (not both; neither means
/// the `paper` preset), then the inline `deck` table merged over it, then `set`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Base {
    /// Embedded preset name (`bdem presets`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub preset: Option<String>,
    /// Deck file, relative to the study file's folder.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub file: Option<PathBuf>,
    /// `KEY=VALUE` overrides as with `--set`, applied last.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub set: Vec<String>,
    /// An inline partial deck merged over the preset or file (a resolved study stores the
    /// whole deck here).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub deck: Option<toml::Table>,
}

/// `[[axis]]`: one varied deck key.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Axis {
    /// Short name (`[a-z0-9_]`, starting with a letter): run ids, columns, terms.
    pub name: String,
    /// Dotted deck key, e.g. `contact.mu`; its values are numbers.
    pub key: String,
    /// The values, distinct and finite (at least one).
    pub values: Vec<f64>,
    /// Axis label of the figures (default: the name).
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub label: String,
}

impl Axis {
    /// The label of the figures: `label`, or the name.
    pub fn label(&self) -> &str {
        if self.label.is_empty() {
            &self.name
        } else {
            &self.label
        }
    }
}

/// `[figure2]`: the sample at some strains, drawn as circles with broken bonds marked.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Figure2Spec {
    /// Axis name -> value of the drawn run; the nearest value of the axis is used.
    pub at: BTreeMap<String, f64>,
    /// Realization drawn (default 1; the last one if the study has fewer).
    #[serde(default = "one_u32")]
    pub realization: u32,
    /// Strains eps_yy of the pictures (the closest recorded state is drawn).
    pub strains: Vec<f64>,
}

fn one_u32() -> u32 {
    1
}

/// `[[figure3]]`: stress-strain curves, a thin line per realization, a thick mean, dots
/// at the mean peaks, one colour per value of `vary`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Figure3Spec {
    /// File stem (`fig3a` -> `figures/fig3a.png` and `.svg`).
    pub name: String,
    /// The axis that varies along the panel.
    pub vary: String,
    /// The other axes' values (nearest available is used, the caption says which).
    #[serde(default)]
    pub fixed: BTreeMap<String, f64>,
    /// Strain axis upper end (default 0.1, as the paper's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub eps_max: Option<f64>,
}

/// What a figure or a regression is about.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Quantity {
    /// Compressive strength sigma_c (MPa in figures and regressions).
    #[serde(rename = "sigma_c")]
    SigmaC,
    /// Young's modulus E (GPa in figures and regressions); "e" is read as "E".
    #[serde(rename = "E", alias = "e")]
    E,
}

impl Quantity {
    /// Its name with unit, for axes and tables.
    pub fn label(self) -> &'static str {
        match self {
            Quantity::SigmaC => "sigma_c (MPa)",
            Quantity::E => "E (GPa)",
        }
    }
}

/// `[[figure4]]`: one point per run, `y` against axis `x`, coloured by axis `color`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Figure4Spec {
    /// File stem.
    pub name: String,
    /// Axis on the abscissa.
    pub x: String,
    /// "sigma_c" or "E".
    pub y: Quantity,
    /// Axis whose value gives the colour.
    pub color: String,
    /// An axis to split by: one panel per value of it (files `NAME_AXIS_VALUE`), so that
    /// the points of one value are not hidden by another's; none (the default): one panel.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub per: Option<String>,
    /// What a point is: "runs" (the default: one per run) or "means" (one per combination
    /// of the axes: the mean of its realizations' values, runs without a value left out).
    #[serde(default, skip_serializing_if = "Points::is_runs")]
    pub points: Points,
}

/// `[[figure4]].points`: one point per run or per combination.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Points {
    /// One point per run.
    #[default]
    Runs,
    /// One point per combination: the mean over its realizations.
    Means,
}

impl Points {
    /// True for the default (skipped when a spec is written).
    pub fn is_runs(&self) -> bool {
        *self == Points::Runs
    }
}

/// `[regression]`: the terms of each headline model (an intercept is always included),
/// and further models fitted side by side. A term is an axis name, `name^2`, `ln(name)` or
/// a product of those joined by `*` ([`crate::study::regression::terms`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RegressionSpec {
    /// Terms of the headline sigma_c model (MPa, linear response).
    pub sigma_c: Vec<String>,
    /// Terms of the headline E model (GPa, linear response).
    pub e: Vec<String>,
    /// `[[regression.panel]]`: further models, in order.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub panel: Vec<ModelSpec>,
}

/// The scale a model fits its response on.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ResponseScale {
    /// y = b0 + sum_k b_k term_k.
    #[default]
    Linear,
    /// ln y = b0 + sum_k b_k term_k (runs with y <= 0 left out, counted).
    Log,
}

/// `[[regression.panel]]`: one model of the panel.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelSpec {
    /// Name in the tables (non-empty, not `headline`, unique among the panel's models of its
    /// quantity).
    pub name: String,
    /// "sigma_c" or "E".
    pub quantity: Quantity,
    /// "linear" (default) or "log".
    #[serde(default, skip_serializing_if = "is_linear")]
    pub response: ResponseScale,
    /// The terms (an intercept is always included).
    pub terms: Vec<String>,
}

fn is_linear(r: &ResponseScale) -> bool {
    *r == ResponseScale::Linear
}

/// Formats an axis value as in run ids and overrides (shortest round-trip form).
pub fn fmt_value(v: f64) -> String {
    format!("{v}")
}

/// True when two axis values are the same (relative 1e-9, absolute 1e-12).
pub fn same_value(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-12 + 1e-9 * a.abs().max(b.abs())
}

impl Base {
    /// The deck as a full TOML table (every key present): preset or file (the `paper`
    /// preset when neither is given, an empty deck under an inline `deck` alone), `deck`
    /// merged, `set` applied, validated. Also the base of `bdem calibrate` files.
    pub fn table(&self) -> Result<toml::Table, StudyError> {
        let b = self;
        let (text, origin) = match (&b.preset, &b.file) {
            (Some(_), Some(_)) => {
                return Err(StudyError::value("base", "preset and file", "one of `base.preset` or `base.file`"))
            }
            (Some(p), None) => (
                preset(p)
                    .ok_or_else(|| {
                        StudyError::value(
                            "base.preset",
                            p,
                            format!(
                                "an embedded preset: {}",
                                PRESETS.iter().map(|p| p.0).collect::<Vec<_>>().join(", ")
                            ),
                        )
                    })?
                    .to_string(),
                format!("preset:{p}"),
            ),
            (None, Some(f)) => {
                (std::fs::read_to_string(f).map_err(|e| StudyError::Io(IoError::at(f, e)))?, f.display().to_string())
            }
            (None, None) if b.deck.is_some() => ("version = 1".to_string(), "inline deck".to_string()),
            (None, None) => (preset("paper").expect("paper preset").to_string(), "preset:paper".to_string()),
        };
        let ctx = format!("base deck ({origin})");
        let mut t: toml::Table = toml::from_str(&text)
            .map_err(|e| StudyError::Deck { context: ctx.clone(), source: DeckError::Syntax(e.to_string()) })?;
        if let Some(d) = &b.deck {
            merge(&mut t, d);
        }
        let mut v = toml::Value::Table(t);
        for s in &b.set {
            apply_override(&mut v, s).map_err(|source| StudyError::Deck { context: ctx.clone(), source })?;
        }
        let t = match v {
            toml::Value::Table(t) => t,
            _ => unreachable!("a deck is a table"),
        };
        // Resolve: every key filled in, and the deck valid.
        let deck = deck_from_table(&t, &ctx)?;
        Ok(toml::from_str(&deck.to_toml()).expect("a resolved deck parses"))
    }
}

fn is_name(s: &str) -> bool {
    let mut c = s.chars();
    matches!(c.next(), Some('a'..='z')) && c.all(|c| matches!(c, 'a'..='z' | '0'..='9' | '_')) && !s.contains("__")
}

/// The value at a dotted key of a TOML table (`contact.mu`), if there is one.
pub fn table_get<'a>(t: &'a toml::Table, key: &str) -> Option<&'a toml::Value> {
    let mut parts = key.split('.');
    let mut v = t.get(parts.next()?)?;
    for p in parts {
        v = v.as_table()?.get(p)?;
    }
    Some(v)
}

fn table_set(t: &mut toml::Table, key: &str, value: toml::Value) {
    let parts: Vec<&str> = key.split('.').collect();
    let mut node = t;
    for p in &parts[..parts.len() - 1] {
        node = node
            .entry(p.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()))
            .as_table_mut()
            .expect("deck sections are tables (checked by the axis validation)");
    }
    node.insert(parts[parts.len() - 1].to_string(), value);
}

/// Merges `from` over `into`: tables key by key (recursively), any other value replaced.
pub fn merge(into: &mut toml::Table, from: &toml::Table) {
    for (k, v) in from {
        match (into.get_mut(k), v) {
            (Some(toml::Value::Table(a)), toml::Value::Table(b)) => merge(a, b),
            _ => {
                into.insert(k.clone(), v.clone());
            }
        }
    }
}

fn deck_from_table(t: &toml::Table, context: &str) -> Result<Deck, StudyError> {
    let text = toml::to_string(t).map_err(|e| StudyError::Other(format!("{context}: {e}")))?;
    Deck::from_toml(&text).map_err(|source| StudyError::Deck { context: context.to_string(), source })
}

impl StudySpec {
    /// Whether `other` is the same experiment: every key equal but the free-text
    /// `description` (a study folder stays resumable when only the words about it
    /// change).
    pub fn same_experiment(&self, other: &StudySpec) -> bool {
        let strip = |s: &StudySpec| StudySpec { description: String::new(), ..s.clone() };
        strip(self) == strip(other)
    }

    /// Parses and validates a study; `dir` is where a `base.file` is looked up.
    pub fn from_toml(text: &str, origin: &str, dir: Option<&Path>) -> Result<StudySpec, StudyError> {
        let mut spec: StudySpec = crate::file_error::parse_keyed(text, origin, "study")?;
        if let (Some(f), Some(d)) = (&spec.base.file, dir) {
            if f.is_relative() {
                spec.base.file = Some(d.join(f));
            }
        }
        spec.validate()?;
        Ok(spec)
    }

    /// Loads `name` (an embedded study) or a path to a study file.
    pub fn load(name_or_path: &str) -> Result<StudySpec, StudyError> {
        if let Some(text) = embedded(name_or_path) {
            return StudySpec::from_toml(text, &format!("study:{name_or_path}"), None);
        }
        let p = Path::new(name_or_path);
        if !p.exists() {
            return Err(StudyError::value(
                "STUDY",
                name_or_path,
                format!(
                    "an embedded study ({}) or the path of a study file",
                    STUDIES.iter().map(|s| s.0).collect::<Vec<_>>().join(", ")
                ),
            ));
        }
        let text = std::fs::read_to_string(p).map_err(|e| StudyError::Io(IoError::at(p, e)))?;
        StudySpec::from_toml(&text, &p.display().to_string(), p.parent())
    }

    /// The base deck as a full TOML table (every key present): preset or file, `deck`
    /// merged, `set` applied, validated ([`Base::table`]).
    pub fn base_table(&self) -> Result<toml::Table, StudyError> {
        self.base.table()
    }

    /// The base deck.
    pub fn base_deck(&self) -> Result<Deck, StudyError> {
        deck_from_table(&self.base_table()?, "base deck")
    }

    fn axis(&self, name: &str, key: &str) -> Result<&Axis, StudyError> {
        self.axes.iter().find(|a| a.name == name).ok_or_else(|| {
            StudyError::value(
                key,
                name,
                format!("an axis name: {}", self.axes.iter().map(|a| a.name.as_str()).collect::<Vec<_>>().join(", ")),
            )
        })
    }

    /// Number of runs of the whole study.
    pub fn run_count(&self) -> usize {
        self.axes.iter().map(|a| a.values.len()).product::<usize>() * self.realizations as usize
    }

    /// Every run of the study, in expansion order (first axis outermost, realization
    /// innermost), with its resolved deck.
    pub fn expand(&self) -> Result<Vec<RunSpec>, StudyError> {
        let base = self.base_table()?;
        let n = self.run_count();
        let mut out = Vec::with_capacity(n);
        let sizes: Vec<usize> = self.axes.iter().map(|a| a.values.len()).collect();
        let combos: usize = sizes.iter().product();
        for c in 0..combos {
            // Mixed-radix digits of c, last axis fastest.
            let mut rest = c;
            let mut digits = vec![0; sizes.len()];
            for k in (0..sizes.len()).rev() {
                digits[k] = rest % sizes[k];
                rest /= sizes[k];
            }
            let mut t = base.clone();
            let mut values = Vec::with_capacity(sizes.len());
            for (a, &d) in self.axes.iter().zip(&digits) {
                let v = a.values[d];
                let tv =
                    axis_value(&base, &a.key, v).map_err(|allowed| StudyError::value(&a.key, fmt_value(v), allowed))?;
                table_set(&mut t, &a.key, tv);
                values.push((a.name.clone(), v));
            }
            let stem: Vec<String> = values.iter().map(|(n, v)| format!("{n}={}", fmt_value(*v))).collect();
            let stem = stem.join("__");
            for r in 1..=self.realizations {
                let seed = self.seed_base + u64::from(r) - 1;
                let mut tr = t.clone();
                table_set(&mut tr, "sample.seed", toml::Value::Integer(seed as i64));
                let id = format!("{stem}__r{r}");
                let deck = deck_from_table(&tr, &format!("run {id}"))?;
                out.push(RunSpec { index: out.len(), id, realization: r, seed, values: values.clone(), deck });
            }
        }
        Ok(out)
    }

    /// `--subset name=v1,v2`: keeps only those values of an axis (they must be values of
    /// it). `name` is the axis name or its deck key.
    pub fn apply_subset(&mut self, spec: &str) -> Result<(), StudyError> {
        let (name, list) = spec.split_once('=').ok_or_else(|| {
            StudyError::value("--subset", spec, "AXIS=V1,V2,... with AXIS an axis name or its deck key")
        })?;
        let name = name.trim();
        let names = self.axes.iter().map(|a| format!("{} ({})", a.name, a.key)).collect::<Vec<_>>().join(", ");
        let axis = self
            .axes
            .iter_mut()
            .find(|a| a.name == name || a.key == name)
            .ok_or_else(|| StudyError::value("--subset", spec, format!("AXIS one of: {names}")))?;
        let allowed = axis.values.iter().map(|v| fmt_value(*v)).collect::<Vec<_>>().join(", ");
        let mut keep = Vec::new();
        for raw in list.split(',') {
            let raw = raw.trim();
            let v: f64 = raw.parse().map_err(|_| {
                StudyError::value(format!("--subset {name}"), raw, format!("a number, one of {allowed}"))
            })?;
            let Some(&found) = axis.values.iter().find(|&&w| same_value(v, w)) else {
                return Err(StudyError::value(format!("--subset {name}"), raw, format!("one of {allowed}")));
            };
            if !keep.iter().any(|&w| same_value(w, found)) {
                keep.push(found);
            }
        }
        // Keep the axis's own order, so ids and indices do not depend on how --subset was typed.
        axis.values.retain(|v| keep.iter().any(|&w| same_value(*v, w)));
        Ok(())
    }

    /// `--realizations R`.
    pub fn set_realizations(&mut self, r: u32) -> Result<(), StudyError> {
        if r == 0 || r > MAX_REALIZATIONS {
            return Err(StudyError::value("--realizations", r.to_string(), format!("1..={MAX_REALIZATIONS}")));
        }
        self.realizations = r;
        Ok(())
    }

    /// `--particles N`: N material particles in a box scaled from the base deck's by
    /// sqrt(N / N_base) in each direction (the same aspect ratio and fill, as the `small`
    /// preset is made from `paper`).
    pub fn set_particles(&mut self, n: usize) -> Result<(), StudyError> {
        if n < 2 {
            return Err(StudyError::value("--particles", n.to_string(), "2 or more"));
        }
        let base = self.base_deck()?;
        let s = (n as f64 / base.sample.n_particles as f64).sqrt();
        self.base.set.push(format!("sample.n_particles={n}"));
        self.base.set.push(format!("sample.box_width_m={:e}", base.sample.box_width_m * s));
        self.base.set.push(format!("sample.box_height_m={:e}", base.sample.box_height_m * s));
        self.base_table()?;
        Ok(())
    }

    /// `--set KEY=VALUE` on the base deck.
    pub fn add_set(&mut self, spec: &str) -> Result<(), StudyError> {
        if spec.split_once('=').map(|(k, _)| k.trim()) == Some("sample.seed") {
            return Err(StudyError::value("--set", spec, "any key but sample.seed (use the study's seed_base)"));
        }
        self.base.set.push(spec.to_string());
        self.base_table()?;
        Ok(())
    }

    /// The study with its base deck resolved into `base.deck` (every key present), so the
    /// stored `study.toml` of an output folder is self-contained.
    pub fn resolved(&self) -> Result<StudySpec, StudyError> {
        let mut s = self.clone();
        s.base = Base { preset: None, file: None, set: Vec::new(), deck: Some(self.base_table()?) };
        Ok(s)
    }

    /// The study as TOML.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a study serialises")
    }

    /// The axis of this name.
    pub fn axis_named(&self, name: &str) -> Option<&Axis> {
        self.axes.iter().find(|a| a.name == name)
    }

    /// The regression terms: `[regression]` or each quantity linear in every axis.
    pub fn regression_terms(&self) -> RegressionSpec {
        self.regression.clone().unwrap_or_else(|| {
            let all: Vec<String> = self.axes.iter().map(|a| a.name.clone()).collect();
            RegressionSpec { sigma_c: all.clone(), e: all, panel: Vec::new() }
        })
    }
}

/// The TOML value an axis value takes at `key`: an integer where the deck has one there
/// (`sample.n_particles`), else a float.
fn axis_value(base: &toml::Table, key: &str, v: f64) -> Result<toml::Value, String> {
    match table_get(base, key) {
        Some(toml::Value::Integer(_)) => {
            if v.fract() == 0.0 && (0.0..9.0e15).contains(&v) {
                Ok(toml::Value::Integer(v as i64))
            } else {
                Err(format!("a whole number >= 0 (`{key}` is an integer)"))
            }
        }
        _ => Ok(toml::Value::Float(v)),
    }
}

#[cfg(test)]
mod tests;
