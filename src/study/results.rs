//! `results.csv`: one row per complete run, in run order, written and read through the
//! `csv` crate with one record type, [`ResultsRow`], whose fields are the columns (names
//! with units, their forms in each field's doc): `run_id, index`, one column per axis,
//! then the run's measures, the E of the two other forms and the quasi-static indicator.
//!
//! Reals are in Rust's shortest round-trip `{:e}` ([`sci`]), the axis values as the deck
//! has them (`{}`), `wall_s` with 3 decimals; an undefined value is an empty field. Tables
//! of studies stored before a column existed (`stop`, the two other E, `e_notes`,
//! `wall_imbalance_at_peak`) read with that field empty ([`ResultsTable::read`]).

use super::spec::StudySpec;
use super::store::RunRow;
use crate::output::csv::{columns, fixed3, sci, sci_opt, write_table, CsvError};
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use std::path::Path;

/// The field of [`ResultsRow`] that stands for the axis columns in its [`columns`].
const AXES_FIELD: &str = "axes";

/// One row of `results.csv`: a complete run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ResultsRow {
    /// `run_id`: the run's id (its folder under `runs/`).
    pub run_id: String,
    /// `index`: the run's position in the study's expansion.
    pub index: usize,
    /// One column per axis, named by the axis, in the study's order: (axis, value as the
    /// deck has it: d_crit in R_max, k_t in k_r; `{}`). Not read by serde:
    /// [`ResultsTable::read`] takes them from the columns that are no field of this record.
    #[serde(serialize_with = "axis_values", deserialize_with = "axis_columns", default)]
    pub axes: Vec<(String, f64)>,
    /// `realization`: realization (1-based).
    pub realization: u32,
    /// `seed`: sample.seed.
    pub seed: u64,
    /// `n_particles`: material particles (count).
    pub n_particles: usize,
    /// `youngs_modulus_pa`: E, the study's band fit (Pa); empty when the band had fewer
    /// than 2 points.
    #[serde(serialize_with = "sci_opt")]
    pub youngs_modulus_pa: Option<f64>,
    /// `sigma_c_pa`: compressive strength sigma_c (Pa).
    #[serde(serialize_with = "sci")]
    pub sigma_c_pa: f64,
    /// `eps_at_peak`: strain at the peak (-).
    #[serde(serialize_with = "sci")]
    pub eps_at_peak: f64,
    /// `peak_at_end_of_curve`: `true` when the maximum is the curve's last point (sigma_c
    /// is then a lower bound).
    pub peak_at_end_of_curve: bool,
    /// `e_fit_points`: points in the E fit band (count).
    pub e_fit_points: usize,
    /// `n_bonds_formed`: bonds formed (count).
    pub n_bonds_formed: usize,
    /// `broken_tension`: bonds broken in tension during compression (count).
    pub broken_tension: usize,
    /// `broken_shear`: bonds broken in shear during compression (count).
    pub broken_shear: usize,
    /// `broken_before_loading_tension`: bonds broken in tension before compression (count).
    pub broken_before_loading_tension: usize,
    /// `broken_before_loading_shear`: bonds broken in shear before compression (count).
    pub broken_before_loading_shear: usize,
    /// `final_eps_yy`: strain at the end of the run (-).
    #[serde(serialize_with = "sci")]
    pub final_eps_yy: f64,
    /// `stop`: why the run ended, `eps_max`, `softened` or `validity_limit`
    /// ([`RunRow::stop`]); empty in tables of studies stored before this column.
    #[serde(default)]
    pub stop: String,
    /// `dt_s`: time step (s).
    #[serde(serialize_with = "sci")]
    pub dt_s: f64,
    /// `wall_speed_m_per_s`: top-wall speed (m/s).
    #[serde(serialize_with = "sci")]
    pub wall_speed_m_per_s: f64,
    /// `steps_total`: steps of settling, relaxation and compression (count).
    pub steps_total: u64,
    /// `wall_s`: wall time of the run (s, 3 decimals).
    #[serde(serialize_with = "fixed3")]
    pub wall_s: f64,
    /// `backend`: what ran it, `cpu` or `cuda`.
    pub backend: String,
    /// `deck_hash`: sha256 of the run's resolved deck (hex).
    pub deck_hash: String,
    /// `youngs_modulus_set_pa`: the slope of the paper's set S ([`super::eforms`], Pa),
    /// also when not positive; empty when it cannot be fitted or the curve was not read.
    #[serde(serialize_with = "sci_opt")]
    pub youngs_modulus_set_pa: Option<f64>,
    /// `youngs_modulus_initial_pa`: the initial tangent's slope (Pa), as the set's.
    #[serde(serialize_with = "sci_opt")]
    pub youngs_modulus_initial_pa: Option<f64>,
    /// `e_notes`: why a form is no modulus, `form: reason` joined by `; `; empty when all
    /// three are.
    #[serde(default)]
    pub e_notes: String,
    /// `wall_imbalance_at_peak`: the quasi-static indicator |F_top - F_bottom| / F_top at
    /// the peak ([`super::quasistatic`], -); empty when undefined or not recorded.
    #[serde(serialize_with = "sci_opt")]
    pub wall_imbalance_at_peak: Option<f64>,
}

impl ResultsRow {
    /// The row of a run, its axes in the order of `spec`.
    pub fn new(spec: &StudySpec, r: &RunRow) -> ResultsRow {
        ResultsRow {
            run_id: r.id.clone(),
            index: r.index,
            axes: spec.axes.iter().map(|a| (a.name.clone(), r.value(&a.name))).collect(),
            realization: r.realization,
            seed: r.seed,
            n_particles: r.n_particles,
            youngs_modulus_pa: r.youngs_modulus_pa,
            sigma_c_pa: r.sigma_c_pa,
            eps_at_peak: r.eps_at_peak,
            peak_at_end_of_curve: r.peak_at_end_of_curve,
            e_fit_points: r.e_fit_points,
            n_bonds_formed: r.n_bonds_formed,
            broken_tension: r.broken_tension,
            broken_shear: r.broken_shear,
            broken_before_loading_tension: r.broken_before_loading_tension,
            broken_before_loading_shear: r.broken_before_loading_shear,
            final_eps_yy: r.final_eps_yy,
            stop: r.stop.clone(),
            dt_s: r.dt_s,
            wall_speed_m_per_s: r.wall_speed_m_per_s,
            steps_total: r.steps_total,
            wall_s: r.wall_s,
            backend: r.backend.clone(),
            deck_hash: r.deck_hash.clone(),
            youngs_modulus_set_pa: other_slope(r, "set"),
            youngs_modulus_initial_pa: other_slope(r, "initial"),
            e_notes: e_notes(r),
            wall_imbalance_at_peak: r.wall_imbalance,
        }
    }

    /// The value of an axis, None when the table has no such column.
    pub fn axis(&self, name: &str) -> Option<f64> {
        self.axes.iter().find(|(n, _)| n == name).map(|(_, v)| *v)
    }
}

/// The axis values as consecutive `{}` fields (their names are in the header).
fn axis_values<S: Serializer>(axes: &[(String, f64)], s: S) -> Result<S::Ok, S::Error> {
    s.collect_seq(axes.iter().map(|(_, v)| v.to_string()))
}

/// A column named `axes` (an axis of that name) is read as an axis by
/// [`ResultsTable::read`], not as this field.
fn axis_columns<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<(String, f64)>, D::Error> {
    serde::de::IgnoredAny::deserialize(d)?;
    Ok(Vec::new())
}

/// A whole `results.csv`: the axis names (in column order) and the rows.
#[derive(Clone, Debug, PartialEq)]
pub struct ResultsTable {
    /// The axis columns' names.
    pub axes: Vec<String>,
    /// One row per complete run.
    pub rows: Vec<ResultsRow>,
}

impl ResultsTable {
    /// The table of a study's complete runs.
    pub fn new(spec: &StudySpec, rows: &[RunRow]) -> ResultsTable {
        ResultsTable {
            axes: spec.axes.iter().map(|a| a.name.clone()).collect(),
            rows: rows.iter().map(|r| ResultsRow::new(spec, r)).collect(),
        }
    }

    /// The header: [`ResultsRow`]'s columns with the axis names in place of `axes`.
    pub fn header(&self) -> Vec<&str> {
        columns::<ResultsRow>()
            .iter()
            .flat_map(|c| if *c == AXES_FIELD { self.axes.iter().map(String::as_str).collect() } else { vec![*c] })
            .collect()
    }

    /// The text of `results.csv`.
    pub fn to_csv(&self) -> String {
        write_table(self.header(), &self.rows)
    }

    /// Reads a `results.csv`: the fields of [`ResultsRow`] by header name, every other
    /// column as an axis. The error names the file and the line.
    pub fn read(path: &Path) -> Result<ResultsTable, CsvError> {
        let err = |source: ::csv::Error| CsvError::TableIn { path: path.display().to_string(), source };
        let mut rd = ::csv::Reader::from_path(path).map_err(err)?;
        let header = rd.headers().map_err(err)?.clone();
        let fields = columns::<ResultsRow>();
        let axes: Vec<(usize, &str)> = header.iter().enumerate().filter(|(_, h)| !fields.contains(h)).collect();
        let mut rows = Vec::new();
        for record in rd.records() {
            let record = record.map_err(err)?;
            let mut row: ResultsRow = record.deserialize(Some(&header)).map_err(err)?;
            for &(k, name) in &axes {
                let v = record[k].parse::<f64>().map_err(|_| CsvError::NotANumber {
                    path: path.display().to_string(),
                    line: record.position().map_or(0, |p| p.line()),
                    column: format!("axis {name}"),
                    value: record[k].to_string(),
                })?;
                row.axes.push((name.to_string(), v));
            }
            rows.push(row);
        }
        Ok(ResultsTable { axes: axes.iter().map(|(_, n)| n.to_string()).collect(), rows })
    }
}

/// The text of `results.csv` of a study's complete runs.
pub fn results_csv(spec: &StudySpec, rows: &[RunRow]) -> String {
    ResultsTable::new(spec, rows).to_csv()
}

/// The slope of a form (Pa), None when not fitted.
fn other_slope(r: &RunRow, form: &str) -> Option<f64> {
    super::eforms::slope(r, form).and_then(|s| s.slope_pa)
}

/// `form: reason; ...` for the forms that are no modulus.
fn e_notes(r: &RunRow) -> String {
    super::eforms::FORMS
        .iter()
        .filter_map(|f| super::eforms::slope(r, f).and_then(|s| s.note).map(|n| format!("{f}: {n}")))
        .collect::<Vec<_>>()
        .join("; ")
}

#[cfg(test)]
mod tests;
