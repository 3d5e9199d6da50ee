//! `results.csv`: one row per complete run, in run order.
//!
//! Columns: `run_id, index`, one column per axis (its name, the value as the deck has
//! it: d_crit in R_max, k_t in k_r), `realization, seed, n_particles,
//! youngs_modulus_pa` (empty when the fit band had fewer than 2 points), `sigma_c_pa,
//! eps_at_peak, peak_at_end_of_curve, e_fit_points, n_bonds_formed, broken_tension,
//! broken_shear` (during compression), `broken_before_loading_tension,
//! broken_before_loading_shear, final_eps_yy, stop` (eps_max, softened or
//! validity_limit: [`RunRow::stop`]), `dt_s, wall_speed_m_per_s, steps_total, wall_s,
//! backend, deck_hash`, then E the two other ways ([`super::eforms`]):
//! `youngs_modulus_set_pa, youngs_modulus_initial_pa` (the slopes, also when not positive;
//! empty when they cannot be fitted or the run's curve was not read) and `e_notes` (why a
//! form is no modulus, `form: reason` joined by `; `; empty when all three are), then
//! `wall_imbalance_at_peak` (the quasi-static indicator |F_top - F_bottom| / F_top at the
//! peak, [`super::quasistatic`]; empty when undefined or not recorded).

use super::spec::StudySpec;
use super::store::RunRow;
use std::fmt::Write;

/// The fixed columns after the axes.
pub const FIXED_COLUMNS: &str = "realization,seed,n_particles,youngs_modulus_pa,sigma_c_pa,eps_at_peak,\
peak_at_end_of_curve,e_fit_points,n_bonds_formed,broken_tension,broken_shear,broken_before_loading_tension,\
broken_before_loading_shear,final_eps_yy,stop,dt_s,wall_speed_m_per_s,steps_total,wall_s,backend,deck_hash,\
youngs_modulus_set_pa,youngs_modulus_initial_pa,e_notes,wall_imbalance_at_peak";

/// The header of `results.csv` for a study.
pub fn header(spec: &StudySpec) -> String {
    let mut h = String::from("run_id,index");
    for a in &spec.axes {
        h.push(',');
        h.push_str(&a.name);
    }
    h.push(',');
    h.push_str(FIXED_COLUMNS);
    h
}

/// The text of `results.csv` (reals in Rust's shortest round-trip form).
pub fn results_csv(spec: &StudySpec, rows: &[RunRow]) -> String {
    let mut s = header(spec);
    s.push('\n');
    for r in rows {
        let _ = write!(s, "{},{}", r.id, r.index);
        for a in &spec.axes {
            let _ = write!(s, ",{}", r.value(&a.name));
        }
        let e = r.youngs_modulus_pa.map(|e| format!("{e:e}")).unwrap_or_default();
        let _ = writeln!(
            s,
            ",{},{},{},{e},{:e},{:e},{},{},{},{},{},{},{},{:e},{},{:e},{:e},{},{:.3},{},{},{},{},{},{}",
            r.realization,
            r.seed,
            r.n_particles,
            r.sigma_c_pa,
            r.eps_at_peak,
            r.peak_at_end_of_curve,
            r.e_fit_points,
            r.n_bonds_formed,
            r.broken_tension,
            r.broken_shear,
            r.broken_before_loading_tension,
            r.broken_before_loading_shear,
            r.final_eps_yy,
            r.stop,
            r.dt_s,
            r.wall_speed_m_per_s,
            r.steps_total,
            r.wall_s,
            r.backend,
            r.deck_hash,
            other_slope(r, "set"),
            other_slope(r, "initial"),
            e_notes(r),
            r.wall_imbalance.map(|x| format!("{x:e}")).unwrap_or_default()
        );
    }
    s
}

/// The slope of a form (Pa, `{:e}`), empty when not fitted.
fn other_slope(r: &RunRow, form: &str) -> String {
    super::eforms::slope(r, form).and_then(|s| s.slope_pa).map(|e| format!("{e:e}")).unwrap_or_default()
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
mod tests {
    use super::*;
    use std::collections::BTreeMap;

    #[test]
    fn one_row_per_run_with_the_axis_columns() {
        let spec = StudySpec::load("paper").unwrap();
        let mut values = BTreeMap::new();
        values.insert("d_crit".to_string(), 0.05);
        values.insert("k_t".to_string(), 1.0);
        values.insert("mu".to_string(), 0.1);
        let row = RunRow {
            id: "d_crit=0.05__k_t=1__mu=0.1__r1".into(),
            index: 12,
            realization: 1,
            seed: 1,
            values,
            n_particles: 4000,
            youngs_modulus_pa: None,
            sigma_c_pa: 2.5e9,
            eps_at_peak: 0.1,
            peak_at_end_of_curve: true,
            e_fit_points: 1,
            n_bonds_formed: 8000,
            broken_tension: 3,
            broken_shear: 40,
            broken_before_loading_tension: 0,
            broken_before_loading_shear: 1,
            final_eps_yy: 0.1,
            stop: "eps_max".into(),
            dt_s: 6.5e-10,
            wall_speed_m_per_s: 0.2,
            steps_total: 10,
            wall_s: 1.23456,
            backend: "cpu".into(),
            deck_hash: "ab".into(),
            bdem_version: "0".into(),
            git_commit: None,
            e_forms: None,
            wall_imbalance: None,
            bottom_wall_recorded: false,
        };
        let t = results_csv(&spec, &[row]);
        let lines: Vec<&str> = t.lines().collect();
        assert_eq!(lines.len(), 2);
        let h: Vec<&str> = lines[0].split(',').collect();
        let v: Vec<&str> = lines[1].split(',').collect();
        assert_eq!(h.len(), v.len());
        let col = |n: &str| v[h.iter().position(|x| *x == n).unwrap()];
        assert_eq!((col("d_crit"), col("k_t"), col("mu")), ("0.05", "1", "0.1"));
        assert_eq!((col("youngs_modulus_pa"), col("sigma_c_pa"), col("broken_shear")), ("", "2.5e9", "40"));
        assert_eq!((col("wall_s"), col("backend"), col("stop")), ("1.235", "cpu", "eps_max"));
    }
}
