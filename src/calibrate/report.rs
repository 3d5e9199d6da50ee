//! `report.md` and the figures of a calibration: the method, the answer with its spread
//! over the realizations, the surrogates' error on the last batch, the runs spent, the
//! family; `figures/convergence.png` (the largest target misfit of each batch's best
//! point and of the best so far, against the runs spent, with the tolerance) and
//! `figures/family.png` (the family of the last inversion in the first two free
//! parameters, log10 of a parameter on a log scale; the measured points and the answer).

use super::driver::{Answer, Calibration, PointResult, Status, TargetStat};
use super::error::CalibError;
use super::spec::{Parameter, Scale, Target};
use super::store::CalibStore;
use crate::output::plot::{render, Figure, Line, Marker, Series};
use crate::study::regression::realizations_for_precision;
use std::fmt::Write;

/// A target's name in the tables: its key, or for a stress at a strain its label.
fn name_of(t: &Target) -> String {
    if t.strain.is_some() {
        t.label()
    } else {
        t.key()
    }
}

/// Size of the figures (px).
pub const FIGURE_SIZE: (u32, u32) = (900, 640);

fn unit_value(v: f64, unit: &str, factor: f64) -> String {
    format!("{:.4} {unit}", v / factor)
}

/// Realizations n for which the 95 % interval of a point's mean, t(0.975, n - 1) cv /
/// sqrt(n), is within the tolerance, for the coefficient of variation cv over the
/// realizations ([`crate::study::regression::realizations_for_precision`]).
fn needed(cv: f64, tol: f64) -> String {
    if !(cv.is_finite() && cv > 0.0) {
        return "n/a (no scatter measured)".into();
    }
    match realizations_for_precision(cv, tol) {
        Some(n) => n.to_string(),
        None => "more than 100000".into(),
    }
}

fn max_abs_misfit(p: &PointResult) -> f64 {
    p.stats.iter().map(|s| s.misfit.abs()).fold(0.0, f64::max)
}

/// The report's text.
pub fn report_md(cal: &Calibration) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# Calibration `{}`\n", cal.name);
    let Some(a) = &cal.answer else {
        let _ = writeln!(s, "Still running: {} of {} runs spent.", cal.runs_spent, cal.budget_runs);
        return s;
    };
    let _ = writeln!(s, "**{}**\n", a.statement);
    // A folder rebuilt from its stored runs (a resume that had nothing left to run) says
    // so, rather than a wall time of 0 s for the calibration.
    let made = if cal.runs_made_now == 0 {
        "none made by this invocation: the folder rebuilt from its stored runs".to_string()
    } else {
        format!(
            "{} made by this invocation, the rest read back from the folder; wall time of this invocation {:.0} s",
            cal.runs_made_now, cal.wall_s
        )
    };
    let _ = writeln!(
        s,
        "Runs: {} of the budget of {} ({made}); {} batches; {} realizations per point (seeds {:?} at every \
         point); backend {} ({}); wall time of the runs {:.0} s (summed over the runs).\n",
        cal.runs_spent,
        cal.budget_runs,
        cal.batches.len(),
        cal.realizations,
        cal.seeds,
        cal.backend,
        cal.device,
        cal.run_wall_s
    );
    let _ = writeln!(s, "## The answer\n");
    let _ = writeln!(s, "| parameter | value | bounds | scale |\n|---|---|---|---|");
    for (p, x) in cal.parameters.iter().zip(&a.point.x) {
        let _ = writeln!(s, "| {} (`{}`) | {:.5} | [{}, {}] | {} |", p.name, p.key, x, p.min, p.max, p.scale.name());
    }
    let _ = writeln!(
        s,
        "\n| target | value | tolerance | achieved mean | sd over realizations | realizations | misfit | met | \
         realizations for a 95 % interval within the tolerance |\n|---|---|---|---|---|---|---|---|---|"
    );
    for (t, st) in cal.targets.iter().zip(&a.point.stats) {
        let f = t.si_value() / t.value;
        let _ = writeln!(
            s,
            "| {} | {} {} | {:.1} % | {} | {} | {} | {:+.2} % | {} | {} |",
            name_of(t),
            t.value,
            t.unit,
            100.0 * t.tolerance,
            unit_value(st.mean, &t.unit, f),
            unit_value(st.sd, &t.unit, f),
            st.n,
            100.0 * st.misfit,
            if st.misfit.abs() <= t.tolerance { "yes" } else { "no" },
            needed(st.sd / st.mean, t.tolerance)
        );
    }
    if let Some(file) = cal.targets.iter().find_map(|t| t.curve.as_ref()) {
        let k = cal.targets.iter().filter(|t| t.curve.is_some()).count();
        let _ = writeln!(
            s,
            "\nThe sigma(eps) rows are the measured curve `{file}` read at {k} points (where it first reaches 1/{k}, \
             2/{k}, ... of its peak; the last is the peak): the point meets the curve when its mean stress at each \
             of them is within the tolerance. `figures/curve.png` draws them with the answer's runs."
        );
    }
    let _ = writeln!(s, "\nRuns of the point: {}.\n", a.point.runs.join(", "));
    if let Some(last) = cal.batches.last() {
        let _ = writeln!(s, "## The surrogates\n");
        let _ = writeln!(
            s,
            "Error of the surrogates fitted before the last batch on its {} points (out of sample, the root mean \
             square of (predicted - mean) / mean), and the surrogates after it:\n",
            last.points.len()
        );
        let _ = writeln!(s, "| target | error on the last batch | form | points | residual s of ln y | R^2 |\n|---|---|---|---|---|---|");
        for (k, t) in cal.targets.iter().enumerate() {
            let err = last.surrogate_error[k]
                .map(|e| format!("{:.2} %", 100.0 * e))
                .unwrap_or("n/a (no earlier surrogate)".into());
            match &last.surrogates[k] {
                Some(sg) => {
                    let _ = writeln!(
                        s,
                        "| {} | {err} | {} | {} | {:.4} | {:.4} |",
                        name_of(t),
                        sg.form.words(),
                        sg.fit.n,
                        sg.residual_se_ln,
                        sg.fit.r2
                    );
                }
                None => {
                    let why = last.fit_errors[k].clone().unwrap_or_default();
                    let _ = writeln!(s, "| {} | {err} | not fitted: {why} | | | |", name_of(t));
                }
            }
        }
        if let Some(inv) = &last.inversion {
            let x = last.recommended_x.clone().unwrap_or_default();
            let at: Vec<String> = cal.parameters.iter().zip(&x).map(|(p, v)| format!("{} = {v:.5}", p.name)).collect();
            let misfits: Vec<String> = cal
                .targets
                .iter()
                .zip(&inv.recommended_misfits)
                .map(|(t, m)| format!("{} {:+.2} %", t.label(), 100.0 * m))
                .collect();
            let _ = writeln!(
                s,
                "\nThe last inversion: recommended point {}, predicted misfits {}; rule: {}.",
                at.join(", "),
                misfits.join(", "),
                inv.rule
            );
        }
    }
    let _ = writeln!(s, "\n## The family\n");
    if a.family_size == 0 {
        let _ =
            writeln!(s, "No grid point of the last inversion meets every target by prediction: the family is empty.");
    } else {
        let _ = writeln!(
            s,
            "{} grid points of the last inversion meet every target within its tolerance by prediction{}. Their range:\n",
            a.family_size,
            if cal.targets.len() < cal.parameters.len() {
                " (fewer targets than free parameters: the targets fix a family, not a point)"
            } else {
                ""
            }
        );
        for (p, r) in cal.parameters.iter().zip(&a.family_range) {
            if let Some((lo, hi)) = r {
                let _ = writeln!(s, "* {}: {:.5} to {:.5}", p.name, lo, hi);
            }
        }
        let _ = writeln!(
            s,
            "\n`calibration.json` (`answer.family`) lists up to 400 of them; `figures/family.png` draws them."
        );
    }
    let _ = writeln!(s, "\n## Batches\n");
    let _ = writeln!(s, "| batch | design | points | runs spent | best max misfit so far |\n|---|---|---|---|---|");
    for b in &cal.batches {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {:.2} % |",
            b.index,
            b.design,
            b.points.len(),
            b.runs_spent,
            100.0 * b.best_max_misfit
        );
    }
    let _ = writeln!(s, "\n## Method\n\n{}.", cal.method);
    let _ = writeln!(
        s,
        "\nA point meets a target when the mean over its realizations is within the target's relative tolerance; \
         only that ends as met. Every point is run on the same {} seeds (common random numbers), so the points are \
         compared on the same samples and the answer is that of these samples: the spread over the realizations (sd \
         above) is the scatter from sample to sample at this size, the standard error of the mean against new samples \
         is sd / sqrt({}), and the last column is how many realizations would bring the 95 % interval of the mean \
         within the tolerance. docs/calibrate/README.md has the method and its limits.",
        cal.realizations, cal.realizations
    );
    if a.status != Status::Met {
        let _ = writeln!(s, "\n**The targets were not met**; the point above is the closest measured, not a solution.");
    }
    s
}

/// Writes report.md and the figures into the folder; returns the figures' errors as
/// notes (a figure that cannot be drawn does not stop the report).
pub fn write_report(store: &CalibStore, cal: &Calibration) -> Result<Vec<String>, CalibError> {
    store.write_file("report.md", report_md(cal).as_bytes())?;
    let mut notes = Vec::new();
    let dir = store.dir.join("figures");
    std::fs::create_dir_all(&dir).map_err(|e| CalibError::io(&dir, e))?;
    // Convergence: the best point of each batch and the best so far.
    let runs: Vec<f64> = cal.batches.iter().map(|b| b.runs_spent as f64).collect();
    let per_batch: Vec<f64> =
        cal.batches.iter().map(|b| 100.0 * b.points.iter().map(max_abs_misfit).fold(f64::INFINITY, f64::min)).collect();
    let so_far: Vec<f64> = cal.batches.iter().map(|b| 100.0 * b.best_max_misfit).collect();
    let tol = cal.targets.iter().map(|t| t.tolerance).fold(f64::INFINITY, f64::min) * 100.0;
    let fig = Figure {
        title: format!("{}: largest target misfit against runs", cal.name),
        x_label: "runs spent".into(),
        y_label: "largest |mean - target| / target (%)".into(),
        series: vec![
            Series { label: "best point of the batch".into(), x: &runs, y: &per_batch, width: 2, color: (90, 90, 200) },
            Series { label: "best so far".into(), x: &runs, y: &so_far, width: 3, color: (200, 60, 40) },
        ],
        lines: vec![Line {
            label: format!("tolerance {tol:.1} %"),
            slope: 0.0,
            intercept: tol,
            x0: 0.0,
            x1: cal.runs_spent as f64,
            color: (40, 140, 40),
        }],
        x_range: Some((0.0, cal.budget_runs as f64)),
        y_range: Some((
            0.0,
            so_far.iter().chain(&per_batch).copied().filter(|v| v.is_finite()).fold(2.0 * tol, f64::max).min(200.0),
        )),
        ..Figure::default()
    };
    if let Err(e) = render(&fig, &dir.join("convergence.png"), FIGURE_SIZE.0, FIGURE_SIZE.1) {
        notes.push(format!("figures/convergence.png: {e}"));
    }
    // The family in the first two parameters (or the first against the misfit in 1D).
    if let Some(a) = &cal.answer {
        let p = &cal.parameters;
        let mut markers: Vec<Marker> = Vec::new();
        let two = p.len() >= 2;
        // A parameter on a log scale is drawn as log10 of its value, so the figure's
        // spacing is the design's (its unit coordinates are linear in ln x).
        let axis = |q: &Parameter, x: f64| if q.scale == Scale::Log { x.log10() } else { x };
        let label = |q: &Parameter| match q.scale {
            Scale::Log => format!("log10 {} ({})", q.name, q.key),
            Scale::Linear => format!("{} ({})", q.name, q.key),
        };
        let x_of = |x: &[f64]| axis(&p[0], x[0]);
        let y_of = |x: &[f64], m: f64| if two { axis(&p[1], x[1]) } else { m };
        for f in &a.family {
            markers.push(Marker { label: String::new(), x: x_of(f), y: y_of(f, 0.0), color: (170, 200, 240) });
        }
        for b in &cal.batches {
            for pt in &b.points {
                markers.push(Marker {
                    label: String::new(),
                    x: x_of(&pt.x),
                    y: y_of(&pt.x, 100.0 * max_abs_misfit(pt)),
                    color: (120, 120, 120),
                });
            }
        }
        if let Some(m) = markers.iter_mut().find(|m| m.color == (170, 200, 240)) {
            m.label = "family (predicted to meet every target)".into();
        }
        if let Some(m) = markers.iter_mut().find(|m| m.color == (120, 120, 120)) {
            m.label = "measured points".into();
        }
        markers.push(Marker {
            label: if a.status == Status::Met { "answer".into() } else { "closest point (targets not met)".into() },
            x: x_of(&a.point.x),
            y: y_of(&a.point.x, 100.0 * max_abs_misfit(&a.point)),
            color: (220, 40, 40),
        });
        let fig = Figure {
            title: format!("{}: the family and the answer", cal.name),
            x_label: label(&p[0]),
            y_label: if two { label(&p[1]) } else { "largest misfit (%)".into() },
            markers,
            x_range: Some((axis(&p[0], p[0].min), axis(&p[0], p[0].max))),
            y_range: two.then(|| (axis(&p[1], p[1].min), axis(&p[1], p[1].max))),
            ..Figure::default()
        };
        if let Err(e) = render(&fig, &dir.join("family.png"), FIGURE_SIZE.0, FIGURE_SIZE.1) {
            notes.push(format!("figures/family.png: {e}"));
        }
        if cal.targets.iter().any(|t| t.strain.is_some()) {
            if let Err(e) = curve_figure(store, cal, a, &dir.join("curve.png")) {
                notes.push(format!("figures/curve.png: {e}"));
            }
        }
    }
    Ok(notes)
}

/// `figures/curve.png`: the stress-at-strain targets (the measured curve's points) and
/// the answer's runs: each realization's curve (the stress source the runs read sigma_c
/// from) and their mean at the targets' strains.
fn curve_figure(store: &CalibStore, cal: &Calibration, a: &Answer, path: &std::path::Path) -> Result<(), String> {
    let points: Vec<(&Target, &TargetStat)> =
        cal.targets.iter().zip(&a.point.stats).filter(|(t, _)| t.strain.is_some()).collect();
    let unit = points[0].0.unit.clone();
    let f = points[0].0.si_value() / points[0].0.value;
    let eps_max = points.iter().map(|(t, _)| t.strain.unwrap_or(0.0)).fold(0.0, f64::max);
    let mut curves: Vec<(Vec<f64>, Vec<f64>)> = Vec::new();
    for id in &a.point.runs {
        let rows = crate::output::csv::read_stress_strain(&store.run_dir(id)).map_err(|e| e.to_string())?;
        let summary = std::fs::read_to_string(store.run_dir(id).join("summary.json")).map_err(|e| e.to_string())?;
        let wall = serde_json::from_str::<serde_json::Value>(&summary)
            .map_err(|e| e.to_string())?
            .get("stress_source")
            .is_some_and(|v| v == "wall");
        let keep: Vec<_> = rows.iter().filter(|r| r.eps_yy <= 1.5 * eps_max).collect();
        curves.push((
            keep.iter().map(|r| 100.0 * r.eps_yy).collect(),
            keep.iter().map(|r| if wall { r.sigma_yy_wall_pa } else { r.sigma_yy_contacts_pa } / f).collect(),
        ));
    }
    let series: Vec<Series> = curves
        .iter()
        .enumerate()
        .map(|(k, (x, y))| Series {
            label: if k == 0 { "the answer's realizations".into() } else { String::new() },
            x,
            y,
            width: 1,
            color: (150, 150, 150),
        })
        .collect();
    let mut markers: Vec<Marker> = Vec::new();
    for (k, (t, st)) in points.iter().enumerate() {
        let x = 100.0 * t.strain.unwrap_or(f64::NAN);
        markers.push(Marker {
            label: if k == 0 { "measured curve (target points)".into() } else { String::new() },
            x,
            y: t.value,
            color: (40, 40, 200),
        });
        markers.push(Marker {
            label: if k == 0 { "mean of the answer's runs".into() } else { String::new() },
            x,
            y: st.mean / f,
            color: (220, 40, 40),
        });
    }
    let fig = Figure {
        title: format!("{}: the measured curve and the answer", cal.name),
        x_label: "strain (%)".into(),
        y_label: format!("stress ({unit})"),
        series,
        markers,
        ..Figure::default()
    };
    render(&fig, path, FIGURE_SIZE.0, FIGURE_SIZE.1).map_err(|e| e.to_string())
}
