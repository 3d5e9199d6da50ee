//! The quasi-static indicator in a study: |F_top - F_bottom| / F_top of the walls'
//! reactions at each run's peak ([`crate::physics::measure::wall_imbalance`]), read from the runs'
//! curves, and the report's section flagging the runs above
//! [`QUASI_STATIC_LIMIT`] (5 %).
//!
//! A sample in quasi-static equilibrium carries its load through both platens alike (up
//! to its weight and, confined, the friction of the side walls); where the two differ,
//! inertia or the damping of the material's motion carries part of it, and sigma_c is then
//! partly a rate effect. Runs recorded before bdem kept the bottom wall's force have no
//! indicator: the section counts them and says so.

use super::figures::RunCurve;
use super::store::RunRow;
use crate::physics::measure::{wall_imbalance, QUASI_STATIC_LIMIT};
use std::fmt::Write as _;

/// The indicator at record `peak` of a curve (the study stress's maximum,
/// [`crate::physics::measure::CurveProperties::peak_index`]), None when undefined. Each row's is set
/// by [`super::eforms::fill`], which reads every curve once for both.
pub fn at(c: &RunCurve, peak: usize) -> Option<f64> {
    let bottom = c.bottom_wall_pa.as_ref()?;
    wall_imbalance(*c.top_wall_pa.get(peak)?, *bottom.get(peak)?)
}

/// The runs above the limit, largest first.
pub fn flagged(rows: &[RunRow]) -> Vec<&RunRow> {
    let mut f: Vec<&RunRow> =
        rows.iter().filter(|r| r.wall_imbalance.is_some_and(|x| x > QUASI_STATIC_LIMIT)).collect();
    f.sort_by(|a, b| b.wall_imbalance.unwrap_or(0.0).total_cmp(&a.wall_imbalance.unwrap_or(0.0)));
    f
}

/// Flagged runs listed by name in the report (the rest are counted).
const LISTED: usize = 20;

/// The report's section "Quasi-static indicator".
pub fn section(rows: &[RunRow]) -> String {
    let mut o = String::from("## Quasi-static indicator\n\n");
    let _ = writeln!(
        o,
        "|F_top - F_bottom| / F_top, the two walls' vertical reactions at the record of sigma_c: in quasi-static \
         equilibrium both platens carry the same load (up to the sample's weight and, confined, the side walls' \
         friction). Runs above {:.0} % are flagged: part of their load is carried by inertia or damping.\n",
        100.0 * QUASI_STATIC_LIMIT
    );
    let recorded = rows.iter().filter(|r| r.bottom_wall_recorded).count();
    let not_recorded = rows.len() - recorded;
    let mut v: Vec<f64> = rows.iter().filter_map(|r| r.wall_imbalance).collect();
    v.sort_by(f64::total_cmp);
    if not_recorded > 0 {
        let _ = writeln!(
            o,
            "{not_recorded} of {} runs were recorded before bdem kept the bottom wall's force: they have no indicator.\n",
            rows.len()
        );
    }
    if v.is_empty() {
        let _ = writeln!(o, "No run has the indicator.");
        return o;
    }
    let q = |f: f64| 100.0 * v[((v.len() - 1) as f64 * f).round() as usize];
    let _ = writeln!(
        o,
        "Over {} runs with the indicator: median {:.2} %, 90th percentile {:.2} %, largest {:.2} %.\n",
        v.len(),
        q(0.5),
        q(0.9),
        q(1.0)
    );
    let f = flagged(rows);
    if f.is_empty() {
        let _ = writeln!(o, "No run is above {:.0} %.", 100.0 * QUASI_STATIC_LIMIT);
        return o;
    }
    let _ = writeln!(o, "{} runs above {:.0} %:\n", f.len(), 100.0 * QUASI_STATIC_LIMIT);
    let _ = writeln!(o, "| run | sigma_c (MPa) | indicator (%) |");
    let _ = writeln!(o, "|---|---|---|");
    for r in f.iter().take(LISTED) {
        let _ =
            writeln!(o, "| {} | {:.2} | {:.2} |", r.id, r.sigma_c_pa / 1e6, 100.0 * r.wall_imbalance.unwrap_or(0.0));
    }
    if f.len() > LISTED {
        let _ = writeln!(o, "\nand {} more (results.csv, column `wall_imbalance_at_peak`).", f.len() - LISTED);
    }
    o
}

#[cfg(test)]
mod tests {
    use super::*;

    fn curve(bottom: Option<Vec<f64>>) -> RunCurve {
        RunCurve {
            eps: vec![0.0, 0.01, 0.02, 0.03],
            stress_mpa: vec![0.0, 10.0, 20.0, 15.0],
            top_wall_pa: vec![0.0, 1e7, 2e7, 1.5e7],
            bottom_wall_pa: bottom,
        }
    }

    /// The indicator is taken at the study stress's peak (index 2 here), from both walls.
    #[test]
    fn at_the_peak_record() {
        let c = curve(Some(vec![0.0, 5e6, 1.8e7, 0.0]));
        let pa: Vec<f64> = c.stress_mpa.iter().map(|s| s * 1e6).collect();
        let pk = crate::physics::measure::curve_properties(&c.eps, &pa).unwrap().peak_index;
        assert_eq!(pk, 2);
        assert_eq!(at(&c, pk), Some(0.2e7 / 2e7));
        assert_eq!(at(&curve(None), pk), None);
    }
}
