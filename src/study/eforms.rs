//! E three ways in a study (src/physics/measure.rs, [`crate::physics::measure::EForms`]): the band before
//! the peak (`youngs_modulus_pa`, bdem's reading), the paper's set S over the whole curve,
//! and the initial tangent after seating; each run's forms from its stored curve, and the
//! report's section: how many runs each form gives a modulus for, why the others do not,
//! and whether E grows with each axis under each form.

use super::figures::read_run_curve;
use super::regression::{distinct, ols};
use super::spec::same_value;
use super::store::{RunRow, Store};
use crate::physics::measure::{curve_properties, Slope, INITIAL_WINDOW_STRAIN, SEATED_FRACTION};
use std::fmt::Write as _;

/// The three forms, in the order of the report.
pub const FORMS: [&str; 3] = ["band", "set", "initial"];

/// Fills each row's [`RunRow::e_forms`] from its `stress_strain.csv` (the forms of runs
/// stored before these columns existed, and a check of those stored since: the curve's
/// reals round-trip, so the numbers are the run's), and from the same read of the curve
/// its quasi-static indicator ([`RunRow::wall_imbalance`] at the peak found for the forms,
/// [`super::quasistatic::at`]; [`RunRow::bottom_wall_recorded`]). Rows whose curve
/// cannot be read keep what they have.
pub fn fill(store: &Store, rows: &mut [RunRow]) {
    let source = store.spec.base_deck().map(|d| d.measure.stress_source).unwrap_or(crate::deck::StressSource::Contacts);
    for r in rows.iter_mut() {
        if let Ok(c) = read_run_curve(&store.run_dir(&r.id), source) {
            r.bottom_wall_recorded = c.bottom_wall_pa.is_some();
            let pa: Vec<f64> = c.stress_mpa.iter().map(|s| s * 1e6).collect();
            let p = curve_properties(&c.eps, &pa);
            if let Some(p) = &p {
                r.e_forms = Some(p.e_forms);
            }
            r.wall_imbalance = p.and_then(|p| super::quasistatic::at(&c, p.peak_index));
        }
    }
}

/// The slope of one form of a row, if the row has the forms.
pub fn slope<'a>(r: &'a RunRow, form: &str) -> Option<&'a Slope> {
    let f = r.e_forms.as_ref()?;
    match form {
        "band" => Some(&f.band),
        "set" => Some(&f.set),
        "initial" => Some(&f.initial),
        _ => None,
    }
}

/// The rows as the study's analysis sees them: `youngs_modulus_pa` replaced by the form
/// `form` where it is a modulus (a positive slope), None where it is not; rows without
/// forms (their curve was not read) keep their band E only if it is positive.
pub fn analysis_rows(form: super::spec::EForm, mut rows: Vec<RunRow>) -> Vec<RunRow> {
    for r in &mut rows {
        r.youngs_modulus_pa = match &r.e_forms {
            Some(_) => modulus_gpa(r, form.name()).map(|e| e * 1e9),
            None => r.youngs_modulus_pa.filter(|e| *e > 0.0),
        };
    }
    rows
}

/// E (GPa) of a row under a form, only when it is a modulus (a positive slope).
pub fn modulus_gpa(r: &RunRow, form: &str) -> Option<f64> {
    slope(r, form).and_then(Slope::modulus_pa).map(|e| e / 1e9)
}

/// The report's section "E three ways".
pub fn section(spec: &super::spec::StudySpec, rows: &[RunRow]) -> String {
    let mut o = String::from("## E three ways\n\n");
    let _ = writeln!(
        o,
        "The paper defines E as the least-squares slope over S = {{(eps, sigma): sigma_c/4 < sigma < 3 sigma_c/4}}, \
         without restricting S to the branch before the peak. **band**: S on the ascending branch before the peak \
         (bdem's E, `youngs_modulus_pa`); **set**: S over the whole curve, as the paper words it; **initial**: the initial tangent, the slope over {INITIAL_WINDOW_STRAIN} of \
         strain from the first record whose stress reaches {SEATED_FRACTION} sigma_c (seating), before the peak. A \
         slope that is not positive, or cannot be fitted, is no modulus: it is counted here with its reason and left \
         out of every mean and fit. The claims, the E regression and the figures use **{}** (the study's `e_form`).\n",
        spec.e_form.name()
    );
    let with: Vec<&RunRow> = rows.iter().filter(|r| r.e_forms.is_some()).collect();
    if with.is_empty() {
        let _ = writeln!(o, "No run's curve could be read: the forms cannot be computed.");
        return o;
    }
    let _ = writeln!(o, "| form | runs with a modulus | no modulus (why) | median E (GPa) |");
    let _ = writeln!(o, "|---|---|---|---|");
    for form in FORMS {
        let mut e: Vec<f64> = with.iter().filter_map(|r| modulus_gpa(r, form)).collect();
        e.sort_by(f64::total_cmp);
        let mut why: std::collections::BTreeMap<&str, usize> = Default::default();
        for r in &with {
            if let Some(n) = slope(r, form).and_then(|s| s.note) {
                *why.entry(n).or_default() += 1;
            }
        }
        let why: Vec<String> = why.iter().map(|(k, v)| format!("{v} {k}")).collect();
        let median = if e.is_empty() { f64::NAN } else { e[e.len() / 2] };
        let _ = writeln!(
            o,
            "| {form} | {} of {} | {} | {} |",
            e.len(),
            with.len(),
            if why.is_empty() { "none".into() } else { why.join(", ") },
            if median.is_finite() { format!("{median:.3}") } else { "n/a".into() }
        );
    }
    let _ = writeln!(
        o,
        "\nMarginal means of E (GPa) over the runs with a modulus, and the slope of E on the axis alone (95 % \
         interval): does E grow with it under each form?\n"
    );
    for a in &spec.axes {
        let values = distinct(rows, &a.name);
        let _ = writeln!(
            o,
            "| {} | {} | slope (GPa per unit) | grows? |",
            a.name,
            values.iter().map(|v| format!("{v}")).collect::<Vec<_>>().join(" | ")
        );
        let _ = writeln!(o, "|---|{}---|---|", "---|".repeat(values.len()));
        for form in FORMS {
            let pts: Vec<(f64, f64)> =
                with.iter().filter_map(|r| modulus_gpa(r, form).map(|e| (r.value(&a.name), e))).collect();
            let cells: Vec<String> = values
                .iter()
                .map(|v| {
                    let at: Vec<f64> = pts.iter().filter(|p| same_value(p.0, *v)).map(|p| p.1).collect();
                    if at.is_empty() {
                        "n/a".into()
                    } else {
                        format!("{:.3}", at.iter().sum::<f64>() / at.len() as f64)
                    }
                })
                .collect();
            let x: Vec<f64> = pts.iter().map(|p| p.0).collect();
            let y: Vec<f64> = pts.iter().map(|p| p.1).collect();
            let (slope, verdict) = match ols("E (GPa)", std::slice::from_ref(&a.name), &[x], &y, spec.realizations) {
                Ok(f) => {
                    let c = &f.coefficients[1];
                    let v = if c.ci95.0 > 0.0 {
                        "yes"
                    } else if c.ci95.1 < 0.0 {
                        "falls"
                    } else {
                        "not established"
                    };
                    (format!("{:.4} [{:.4}, {:.4}]", c.estimate, c.ci95.0, c.ci95.1), v)
                }
                Err(_) => ("n/a".into(), "n/a"),
            };
            let _ = writeln!(o, "| {form} | {} | {slope} | {verdict} |", cells.join(" | "));
        }
        let _ = writeln!(o);
    }
    o
}
