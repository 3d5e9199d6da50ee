//! The calibration loop: the Latin hypercube, then batches around the surrogates'
//! predicted solution, until the mean over the realizations at a point meets every target
//! within its tolerance, the targets are out of reach, or the budget is spent.
//!
//! Batch k: design (k = 0: [`super::lhs`]; later: [`super::design`] around the last
//! inversion's recommended point), cut to the whole points the budget still pays for; run
//! its points x realizations (realization r has sample.seed = seed_base + r - 1 at every
//! point: common random numbers), each run stored as it finishes; the points' means and
//! standard deviations; the last surrogates' error on the new points (out of sample); the
//! surrogates fitted again on every point; the inversion. Then:
//!
//! * **met** when a measured point's mean meets every target within its tolerance (the
//!   one with the smallest largest misfit, if several);
//! * **unreachable** when, in two batches in a row, the surrogates' best point misses a
//!   target by more than its tolerance and the target is outside the 95 % prediction
//!   interval there;
//! * **budget spent** when the budget cannot pay for another point.
//!
//! Only "met" is a success; the other two end with the closest point measured (the
//! smallest sum of squared relative misfits of its means), said as such.

use super::design::next_batch;
use super::engine::{Evaluator, Outcome, PlannedRun};
use super::error::CalibError;
use super::invert::{invert, Inversion};
use super::lhs::latin_hypercube;
use super::spec::{CalibSpec, Parameter, Quantity, Target};
use super::store::{CalibStore, RunRecord};
use super::surrogate::{fit, Predicted, Surrogate};
use serde::Serialize;
use std::sync::Mutex;
use std::time::Instant;

/// Inversions in a row that find the targets out of reach before the calibration stops.
pub const UNREACHABLE_BATCHES: usize = 2;

/// How the calibration ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    /// A measured point meets every target.
    Met,
    /// The targets are out of reach within the bounds (by the surrogates, twice).
    Unreachable,
    /// The budget is spent without a point meeting every target.
    BudgetSpent,
}

/// One target's statistics at a point over its realizations.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TargetStat {
    /// The quantity.
    pub quantity: Quantity,
    /// The target's key among the runs' values ([`Target::key`]).
    pub key: String,
    /// Mean over the realizations that have it (SI units).
    pub mean: f64,
    /// Sample standard deviation over them (SI units; 0 with one).
    pub sd: f64,
    /// Realizations that have it.
    pub n: usize,
    /// Relative misfit (mean - T) / T.
    pub misfit: f64,
}

/// A measured point.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PointResult {
    /// Batch.
    pub batch: usize,
    /// Point in the batch.
    pub point: usize,
    /// Unit coordinates.
    pub u: Vec<f64>,
    /// Deck values.
    pub x: Vec<f64>,
    /// Its runs' ids.
    pub runs: Vec<String>,
    /// Runs that failed.
    pub failed: usize,
    /// Per target.
    pub stats: Vec<TargetStat>,
    /// Every target met within its tolerance (every realization has every quantity).
    pub meets: bool,
    /// Sum of squared misfits (infinite when a target has no value).
    pub objective: f64,
}

/// One batch.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BatchRecord {
    /// Index (0: the Latin hypercube).
    pub index: usize,
    /// What placed its points.
    pub design: String,
    /// Its points.
    pub points: Vec<PointResult>,
    /// Runs spent after it, in all.
    pub runs_spent: usize,
    /// Per target: the root mean square of the relative error of the previous batch's
    /// surrogates on this batch's point means, (yhat - mean) / mean (out of sample; None
    /// for the first batch or a target without a previous surrogate).
    pub surrogate_error: Vec<Option<f64>>,
    /// The surrogates fitted on every point so far (None where the fit failed: `fit_errors`).
    pub surrogates: Vec<Option<Surrogate>>,
    /// Why a surrogate could not be fitted.
    pub fit_errors: Vec<Option<String>>,
    /// The inversion of the surrogates (None without every surrogate).
    pub inversion: Option<Inversion>,
    /// The inversion's recommended point in deck values.
    pub recommended_x: Option<Vec<f64>>,
    /// The smallest largest |misfit| of a point measured so far.
    pub best_max_misfit: f64,
}

/// The answer.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Answer {
    /// How it ended.
    pub status: Status,
    /// The outcome in one sentence (the success, or why not and the closest point).
    pub statement: String,
    /// The point that meets the targets, or the closest measured.
    pub point: PointResult,
    /// The family of the last inversion in deck values (at most
    /// [`super::invert::FAMILY_KEPT`] points), and its size on the grid.
    pub family: Vec<Vec<f64>>,
    /// Grid points in the family.
    pub family_size: usize,
    /// Per parameter, the family's range in deck values.
    pub family_range: Vec<Option<(f64, f64)>>,
    /// How the recommended point of the inversion was chosen.
    pub rule: Option<String>,
}

/// Everything `calibration.json` holds.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Calibration {
    /// bdem version.
    pub bdem_version: String,
    /// The calibration's name.
    pub name: String,
    /// The method, in words.
    pub method: String,
    /// The targets.
    pub targets: Vec<Target>,
    /// The free parameters.
    pub parameters: Vec<Parameter>,
    /// Realizations per point.
    pub realizations: u32,
    /// Their seeds (the same at every point).
    pub seeds: Vec<u64>,
    /// The budget (runs).
    pub budget_runs: usize,
    /// Runs spent.
    pub runs_spent: usize,
    /// Runs made by this invocation (the rest were read back from the folder).
    pub runs_made_now: usize,
    /// Backend and device.
    pub backend: String,
    /// The device, in words.
    pub device: String,
    /// Wall time of this invocation (s).
    pub wall_s: f64,
    /// Sum of the stored runs' wall times (s).
    pub run_wall_s: f64,
    /// Every batch.
    pub batches: Vec<BatchRecord>,
    /// The answer (None while running).
    pub answer: Option<Answer>,
}

/// The method, as `calibration.json` and report.md state it.
pub const METHOD: &str = "Latin hypercube first batch (maximin of 64, seeded), common random numbers (the same \
     realization seeds at every point); per target a least-squares surrogate of ln(quantity) in the unit \
     coordinates of the free parameters (quadratic with enough points, else linear), with its residual standard \
     error and 95 % prediction interval; the surrogates inverted by minimising the sum of squared relative misfits \
     over the box; later batches at the recommended point, around it (a neighbourhood halving per batch) and where \
     the surrogates are least certain; stop when a point's realization mean meets every target within its \
     tolerance, when the targets are out of reach twice in a row, or when the budget is spent";

fn stats_of(targets: &[Target], recs: &[&RunRecord]) -> Vec<TargetStat> {
    targets
        .iter()
        .map(|t| {
            let key = t.key();
            let v: Vec<f64> = recs.iter().filter_map(|r| r.values.get(&key).copied()).collect();
            let n = v.len();
            let mean = if n == 0 { f64::NAN } else { v.iter().sum::<f64>() / n as f64 };
            let sd =
                if n < 2 { 0.0 } else { (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt() };
            TargetStat { quantity: t.quantity, key, mean, sd, n, misfit: t.misfit(mean) }
        })
        .collect()
}

fn point_result(spec: &CalibSpec, batch: usize, point: usize, u: &[f64], recs: &[&RunRecord]) -> PointResult {
    let stats = stats_of(&spec.targets, recs);
    let complete = stats.iter().all(|s| s.n == recs.len() && s.n > 0);
    let meets = complete && spec.targets.iter().zip(&stats).all(|(t, s)| s.misfit.abs() <= t.tolerance);
    let objective = stats.iter().map(|s| s.misfit * s.misfit).sum::<f64>();
    PointResult {
        batch,
        point,
        u: u.to_vec(),
        x: spec.parameters.iter().zip(u).map(|(p, u)| p.from_unit(*u)).collect(),
        runs: recs.iter().map(|r| r.id.clone()).collect(),
        failed: recs.iter().filter(|r| r.error.is_some()).count(),
        stats,
        meets,
        objective: if objective.is_finite() { objective } else { f64::INFINITY },
    }
}

fn max_misfit(p: &PointResult) -> f64 {
    p.stats.iter().map(|s| s.misfit.abs()).fold(0.0, |a, b| if b.is_nan() { f64::INFINITY } else { a.max(b) })
}

fn pct(x: f64) -> String {
    format!("{:+.1} %", 100.0 * x)
}

fn describe(spec: &CalibSpec, p: &PointResult) -> String {
    let at: Vec<String> = spec.parameters.iter().zip(&p.x).map(|(q, x)| format!("{} = {:.4}", q.name, x)).collect();
    let mis: Vec<String> =
        spec.targets.iter().zip(&p.stats).map(|(t, s)| format!("{} {}", t.label(), pct(s.misfit))).collect();
    format!("{} (batch {}, point {}; misfits {})", at.join(", "), p.batch, p.point, mis.join(", "))
}

/// Runs the calibration `spec` (resolved) in `store` on `eval`, printing one line per
/// event through `log`. Resumes: stored runs are read back, not run again.
pub fn calibrate(
    spec: &CalibSpec,
    store: &CalibStore,
    eval: &dyn Evaluator,
    log: &(dyn Fn(&str) + Sync),
) -> Result<Calibration, CalibError> {
    let t0 = Instant::now();
    let d = spec.dim();
    let r_n = spec.realizations;
    let fixed = spec.fixed_table()?;
    let names: Vec<String> = spec.parameters.iter().map(|p| p.name.clone()).collect();
    let prior: Vec<f64> = spec.parameters.iter().map(Parameter::prior_unit).collect();
    let mut cal = Calibration {
        bdem_version: env!("CARGO_PKG_VERSION").into(),
        name: spec.name.clone(),
        method: METHOD.into(),
        targets: spec.targets.clone(),
        parameters: spec.parameters.clone(),
        realizations: r_n,
        seeds: (1..=r_n).map(|r| spec.seed_of(r)).collect(),
        budget_runs: spec.budget_runs,
        runs_spent: 0,
        runs_made_now: 0,
        backend: eval.name(),
        device: eval.device(),
        wall_s: 0.0,
        run_wall_s: 0.0,
        batches: Vec::new(),
        answer: None,
    };
    let mut all: Vec<PointResult> = Vec::new();
    let mut surrogates: Vec<Option<Surrogate>> = vec![None; spec.targets.len()];
    let mut last_inv: Option<Inversion> = None;
    let mut streak = 0;
    let mut status = None;
    for k in 0.. {
        let room = (spec.budget_runs - cal.runs_spent) / r_n as usize;
        if room == 0 {
            status = Some(Status::BudgetSpent);
            break;
        }
        let (mut design, what) = match &last_inv {
            None if k == 0 => (latin_hypercube(spec.first_batch_points(), d, spec.seed), "latin hypercube".to_string()),
            None => (
                latin_hypercube(spec.batch_points(), d, spec.seed.wrapping_add(k as u64)),
                "latin hypercube (no surrogate to invert yet)".to_string(),
            ),
            Some(inv) => {
                let measured: Vec<Vec<f64>> = all.iter().map(|p| p.u.clone()).collect();
                let unc = |u: &[f64]| surrogates.iter().flatten().map(|s| s.predict(u).ln_se_mean).sum::<f64>();
                (
                    next_batch(k, spec.batch_points(), &inv.recommended_u, &measured, &inv.family, &unc, spec.seed),
                    format!(
                        "around the recommended point (half-width {}) and where least certain {}",
                        super::design::radius(k),
                        if inv.family.is_empty() { "in the box" } else { "on the predicted family" }
                    ),
                )
            }
        };
        design.truncate(room);
        // The runs of the batch; those stored already are read back.
        let mut planned: Vec<(usize, u32, Vec<f64>, PlannedRun)> = Vec::new();
        for (j, u) in design.iter().enumerate() {
            let x: Vec<f64> = spec.parameters.iter().zip(u).map(|(p, u)| p.from_unit(*u)).collect();
            for r in 1..=r_n {
                let id = format!("b{k:02}-p{j:02}-r{r}");
                let deck = spec.deck_at(&fixed, &x, spec.seed_of(r))?;
                let checkpoint = Some(store.checkpoint_path(&id));
                planned.push((j, r, x.clone(), PlannedRun { id, deck, checkpoint }));
            }
        }
        let todo: Vec<PlannedRun> =
            planned.iter().filter(|p| store.load(&p.3.id, &p.3.deck.hash()).is_none()).map(|p| p.3.clone()).collect();
        log(&format!(
            "batch {k} ({what}): {} points x {r_n} realizations, {} stored, {} to run",
            design.len(),
            planned.len() - todo.len(),
            todo.len()
        ));
        let errors: Mutex<Vec<String>> = Mutex::new(Vec::new());
        let made = Mutex::new(0usize);
        let on_done = |run: &PlannedRun, res: Result<Outcome, String>| {
            let (j, r, x) =
                planned.iter().find(|p| p.3.id == run.id).map(|p| (p.0, p.1, p.2.clone())).expect("planned");
            let (values, peak_end, wall, files, error) = match res {
                Ok(o) => (o.values, o.peak_at_end_of_curve, o.wall_s, o.files, None),
                Err(e) => (Default::default(), false, 0.0, Vec::new(), Some(e)),
            };
            let rec = RunRecord {
                id: run.id.clone(),
                batch: k,
                point: j,
                realization: r,
                seed: spec.seed_of(r),
                u: design[j].clone(),
                x,
                deck_hash: run.deck.hash(),
                values,
                peak_at_end_of_curve: peak_end,
                error: error.clone(),
                wall_s: wall,
                backend: eval.name(),
            };
            let line = match store.write_run(&rec, &files) {
                Ok(()) => {
                    *made.lock().expect("lock") += 1;
                    match &error {
                        None => {
                            let v: Vec<String> = spec
                                .targets
                                .iter()
                                .map(|t| {
                                    let val = rec.values.get(&t.key()).copied().unwrap_or(f64::NAN);
                                    format!("{} = {:.4e}", t.label(), val)
                                })
                                .collect();
                            format!("{}: {}, {:.1} s", run.id, v.join(", "), wall)
                        }
                        Some(e) => format!("{}: FAILED: {}", run.id, e.lines().next().unwrap_or("")),
                    }
                }
                Err(e) => {
                    errors.lock().expect("lock").push(format!("{}: {e}", run.id));
                    format!("{}: cannot store: {e}", run.id)
                }
            };
            log(&line);
        };
        if !todo.is_empty() {
            eval.run(&todo, &on_done)?;
        }
        cal.runs_made_now += *made.lock().expect("lock");
        if let Some(e) = errors.lock().expect("lock").first() {
            return Err(CalibError::Store(e.clone()));
        }
        // Read every run of the batch back from the folder (the same numbers whether
        // run now or before a kill).
        let mut recs: Vec<RunRecord> = Vec::with_capacity(planned.len());
        for p in &planned {
            let rec = store
                .load(&p.3.id, &p.3.deck.hash())
                .ok_or_else(|| CalibError::Store(format!("run {} did not finish (the backend stopped?)", p.3.id)))?;
            recs.push(rec);
        }
        cal.runs_spent += recs.len();
        cal.run_wall_s += recs.iter().map(|r| r.wall_s).sum::<f64>();
        let points: Vec<PointResult> = design
            .iter()
            .enumerate()
            .map(|(j, u)| {
                let mine: Vec<&RunRecord> = recs.iter().filter(|r| r.point == j).collect();
                point_result(spec, k, j, u, &mine)
            })
            .collect();
        // The last surrogates on the new points, out of sample.
        let surrogate_error: Vec<Option<f64>> = (0..spec.targets.len())
            .map(|t| {
                let s = surrogates[t].as_ref()?;
                let e: Vec<f64> = points
                    .iter()
                    .filter(|p| p.stats[t].n > 0)
                    .map(|p| (s.predict(&p.u).value - p.stats[t].mean) / p.stats[t].mean)
                    .collect();
                (!e.is_empty()).then(|| (e.iter().map(|x| x * x).sum::<f64>() / e.len() as f64).sqrt())
            })
            .collect();
        all.extend(points.iter().cloned());
        let mut fit_errors = Vec::new();
        for (t, s) in surrogates.iter_mut().enumerate() {
            let obs: Vec<(Vec<f64>, f64)> = all.iter().map(|p| (p.u.clone(), p.stats[t].mean)).collect();
            match fit(&names, &obs, r_n) {
                Ok(f) => {
                    *s = Some(f);
                    fit_errors.push(None);
                }
                Err(e) => {
                    *s = None;
                    fit_errors.push(Some(e.to_string()));
                }
            }
        }
        let inversion = surrogates.iter().all(Option::is_some).then(|| {
            let pred = |u: &[f64]| -> Vec<Predicted> { surrogates.iter().flatten().map(|s| s.predict(u)).collect() };
            invert(d, &spec.targets, &pred, &prior)
        });
        let best = all.iter().min_by(|a, b| max_misfit(a).total_cmp(&max_misfit(b))).expect("points");
        let best_max_misfit = max_misfit(best);
        let recommended_x = inversion
            .as_ref()
            .map(|inv| spec.parameters.iter().zip(&inv.recommended_u).map(|(p, u)| p.from_unit(*u)).collect());
        if let Some(inv) = &inversion {
            let at: Vec<String> = names
                .iter()
                .zip(recommended_x.as_ref().expect("with the inversion"))
                .map(|(n, x): (&String, &f64)| format!("{n} = {x:.4}"))
                .collect();
            log(&format!(
                "batch {k}: best point so far misses by {:.1} % at most; surrogates recommend {} (predicted misfits {})",
                100.0 * best_max_misfit,
                at.join(", "),
                inv.recommended_misfits.iter().map(|m| pct(*m)).collect::<Vec<_>>().join(", ")
            ));
        }
        // A measured curve is minimised, not reached: its points rarely all fit, and the
        // batches go on closing in on the surrogates' best point until the budget is spent.
        let out_of_reach = !spec.has_curve()
            && inversion.as_ref().is_some_and(|i| !i.reachable && i.outside_interval.iter().any(|o| *o));
        streak = if out_of_reach { streak + 1 } else { 0 };
        cal.batches.push(BatchRecord {
            index: k,
            design: what,
            points,
            runs_spent: cal.runs_spent,
            surrogate_error,
            surrogates: surrogates.clone(),
            fit_errors,
            inversion: inversion.clone(),
            recommended_x,
            best_max_misfit,
        });
        if inversion.is_some() {
            last_inv = inversion;
        }
        cal.wall_s = t0.elapsed().as_secs_f64();
        store.write_json("calibration.json", &cal)?;
        if all.iter().any(|p| p.meets) {
            status = Some(Status::Met);
            break;
        }
        if streak >= UNREACHABLE_BATCHES {
            status = Some(Status::Unreachable);
            break;
        }
    }
    let status = status.expect("the loop ends with a status");
    let point = if status == Status::Met {
        all.iter().filter(|p| p.meets).min_by(|a, b| max_misfit(a).total_cmp(&max_misfit(b)))
    } else {
        all.iter().min_by(|a, b| a.objective.total_cmp(&b.objective))
    }
    .expect("at least one point")
    .clone();
    let statement = match status {
        Status::Met => format!(
            "met: the mean over {r_n} realizations at {} meets every target within its tolerance, after {} runs",
            describe(spec, &point),
            cal.runs_spent
        ),
        Status::Unreachable => {
            let inv = last_inv.as_ref().expect("an inversion");
            let which: Vec<String> = spec
                .targets
                .iter()
                .zip(&inv.best_misfits)
                .zip(&inv.outside_interval)
                .filter(|((t, m), o)| **o && m.abs() > t.tolerance)
                .map(|((t, m), _)| format!("{} ({} at best)", t.label(), pct(*m)))
                .collect();
            format!(
                "NOT met: the targets are out of reach within the bounds: the surrogates' best point misses {} beyond \
                 the tolerance and outside the 95 % prediction interval, {UNREACHABLE_BATCHES} batches in a row; the \
                 closest point measured is {}; {} of {} runs spent",
                which.join(", "),
                describe(spec, &point),
                cal.runs_spent,
                spec.budget_runs
            )
        }
        Status::BudgetSpent => format!(
            "NOT met: the budget of {} runs is spent and no point's mean meets every target; the closest point measured \
             is {}",
            spec.budget_runs,
            describe(spec, &point)
        ),
    };
    log(&statement);
    let to_x = |u: &[f64]| -> Vec<f64> { spec.parameters.iter().zip(u).map(|(p, u)| p.from_unit(*u)).collect() };
    cal.answer = Some(Answer {
        status,
        statement,
        point,
        family: last_inv.as_ref().map(|i| i.family.iter().map(|u| to_x(u)).collect()).unwrap_or_default(),
        family_size: last_inv.as_ref().map(|i| i.family_size).unwrap_or(0),
        family_range: last_inv
            .as_ref()
            .map(|i| {
                i.family_range
                    .iter()
                    .zip(&spec.parameters)
                    .map(|(r, p)| r.map(|(a, b)| (p.from_unit(a), p.from_unit(b))))
                    .collect()
            })
            .unwrap_or_else(|| vec![None; d]),
        rule: last_inv.as_ref().map(|i| i.rule.to_string()),
    });
    cal.wall_s = t0.elapsed().as_secs_f64();
    store.write_json("calibration.json", &cal)?;
    Ok(cal)
}
