//! Building a study's products from its stored runs: `results.csv`, the figures,
//! `regression.json` and `report.md`, which states each claim of the paper beside our
//! number.
//!
//! The claims (Chepelenkova & Lisitsa 2024, abstract and conclusions): sigma_c grows
//! linearly with d_crit and with k_t and quadratically with mu; E grows with every
//! parameter; the regression of sigma_c has an error of 4.83 %; the realizations used (5)
//! do not establish the dependence of E. How each is tested is written in the report
//! beside the number. The paper does not define its 4.83 %: the report's regression
//! panel ([`super::regression::panel`]) gives every model of `[regression]` with several
//! error measures and says which of them land within a factor 1.5 of it.

mod panel_md;
mod tables;

use super::figures::{self, Drawn};
use super::regression::panel::{self, build_panel, DataSet, Panel, PanelFit};
use super::regression::{fit_terms, marginal_means, poly_fit, pooled_cv, realizations_for_precision, Fit};
use super::results::results_csv;
use super::spec::{fmt_value, Quantity, StudyError};
use super::store::{RunRow, Session, Status, Store};
use crate::output::write_atomic;
use serde::Serialize;
use std::fmt::Write;
use std::path::{Path, PathBuf};
use tables::f4;

/// The paper's error of its sigma_c regression (%), which it does not define.
pub const PAPER_REGRESSION_ERROR_PERCENT: f64 = panel::PAPER_ERROR_PERCENT;

/// Relative half-width of the 95 % interval of a combination's mean used to say how many
/// realizations would pin it down.
pub const PRECISION_TARGET: f64 = 0.05;

/// What [`build`] made.
#[derive(Clone, Debug)]
pub struct Built {
    /// Complete runs.
    pub rows: Vec<RunRow>,
    /// Status of the whole study.
    pub status: Status,
    /// The headline sigma_c and E fits, on the runs without the censored ones (Err where
    /// they could not be made, with the reason).
    pub sigma_c_fit: Result<Fit, String>,
    /// See above.
    pub e_fit: Result<Fit, String>,
    /// Every model of `[regression]` side by side.
    pub panel: Panel,
    /// Figures drawn.
    pub figures: Vec<Drawn>,
    /// `report.md`.
    pub report: PathBuf,
}

/// `regression.json`: the headline fits (on the runs, censored runs out) as before the
/// panel, and the whole panel.
#[derive(Serialize)]
struct RegressionJson<'a> {
    sigma_c: Option<&'a Fit>,
    sigma_c_error: Option<&'a str>,
    e: Option<&'a Fit>,
    e_error: Option<&'a str>,
    panel: &'a Panel,
}

fn fit_result(p: &Panel, q: Quantity) -> Result<Fit, String> {
    match p.headline(q, DataSet::Runs, false) {
        Some(PanelFit { fit: Some(f), .. }) => Ok(f.clone()),
        Some(PanelFit { error: Some(e), .. }) => Err(e.clone()),
        _ => Err("no headline fit".into()),
    }
}

/// Why a study's tables and report could not be built (a figure that cannot be drawn is
/// not one: the report says so in its place).
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// The study file in the folder does not expand into its runs.
    #[error(transparent)]
    Spec(#[from] StudyError),
    /// A file of the report could not be written.
    #[error("cannot write {path}: {source}")]
    Write {
        /// The file or folder.
        path: String,
        /// The cause.
        source: std::io::Error,
    },
}

fn io(p: &Path) -> impl FnOnce(std::io::Error) -> ReportError + '_ {
    move |source| ReportError::Write { path: p.display().to_string(), source }
}

/// Builds `results.csv`, `regression.json`, `figures/` and `report.md` in the study folder
/// from its complete runs (any number of them; what cannot be computed is said).
pub fn build(store: &Store) -> Result<Built, ReportError> {
    let spec = &store.spec;
    let runs = spec.expand()?;
    let mut rows = store.rows(&runs);
    super::eforms::fill(store, &mut rows);
    let status = store.status(&runs);
    let dir = &store.dir;
    let p = dir.join("results.csv");
    write_atomic(&p, results_csv(spec, &rows).as_bytes()).map_err(io(&p))?;
    // From here on E is the study's form (`e_form`), and only where it is a modulus: a
    // slope that is not positive, or not fitted, is never fed into a fit or a figure.
    let all_rows = rows.clone();
    let rows = super::eforms::analysis_rows(spec.e_form, rows);

    let panel = build_panel(spec, &rows);
    let sigma_c_fit = fit_result(&panel, Quantity::SigmaC);
    let e_fit = fit_result(&panel, Quantity::E);
    let rj = RegressionJson {
        sigma_c: sigma_c_fit.as_ref().ok(),
        sigma_c_error: sigma_c_fit.as_ref().err().map(String::as_str),
        e: e_fit.as_ref().ok(),
        e_error: e_fit.as_ref().err().map(String::as_str),
        panel: &panel,
    };
    let p = dir.join("regression.json");
    let mut j = serde_json::to_string_pretty(&rj).expect("serialises");
    j.push('\n');
    write_atomic(&p, j.as_bytes()).map_err(io(&p))?;

    let fig_dir = dir.join("figures");
    std::fs::create_dir_all(&fig_dir).map_err(io(&fig_dir))?;
    let mut figs = Vec::new();
    let mut fig_errors = Vec::new();
    match figures::figure2(store, &fig_dir) {
        Ok(Some(d)) => figs.push(d),
        Ok(None) => {}
        Err(e) => fig_errors.push(format!("fig2: {e}")),
    }
    match figures::figure3(store, &rows, &fig_dir) {
        Ok(d) => figs.extend(d),
        Err(e) => fig_errors.push(format!("fig3: {e}")),
    }
    match figures::figure4(spec, &rows, &fig_dir) {
        Ok(d) => figs.extend(d),
        Err(e) => fig_errors.push(format!("fig4: {e}")),
    }

    let md = report_md(store, &rows, &all_rows, &status, &sigma_c_fit, &e_fit, &panel, &figs, &fig_errors);
    let report = dir.join("report.md");
    write_atomic(&report, md.as_bytes()).map_err(io(&report))?;
    Ok(Built { rows, status, sigma_c_fit, e_fit, panel, figures: figs, report })
}

fn coef_txt(f: &Fit, term: &str) -> String {
    match f.coef(term) {
        Some(c) => format!(
            "{} [{}, {}] (p = {})",
            f4(c.estimate),
            f4(c.ci95.0),
            f4(c.ci95.1),
            if c.p_value < 1e-4 { "< 1e-4".to_string() } else { format!("{:.4}", c.p_value) }
        ),
        None => "not fitted".into(),
    }
}

fn direction(f: &Fit, term: &str) -> &'static str {
    match f.coef(term) {
        Some(c) if c.ci95.0 > 0.0 => "increasing (95 % CI above 0)",
        Some(c) if c.ci95.1 < 0.0 => "decreasing (95 % CI below 0)",
        Some(_) => "not established (95 % CI contains 0)",
        None => "not tested (term not in the fit)",
    }
}

fn means_txt(m: &[(f64, f64, usize)]) -> String {
    m.iter().map(|(v, y, _)| format!("{}: {}", fmt_value(*v), f4(*y))).collect::<Vec<_>>().join("; ")
}

/// Curvature test of a linear claim: refit with `axis^2` added and report its p-value.
fn curvature(store: &Store, rows: &[RunRow], q: Quantity, base: &[String], axis: &str) -> String {
    let sq = format!("{axis}^2");
    if base.contains(&sq) {
        return "the model already has the square term".into();
    }
    let mut terms = base.to_vec();
    terms.push(sq.clone());
    match fit_terms(&store.spec, rows, q, &terms) {
        Ok(f) if f.coef(&sq).is_some() => {
            let c = f.coef(&sq).expect("checked");
            format!(
                "{sq} added: {} -> {}",
                coef_txt(&f, &sq),
                if c.p_value < 0.05 { "significant curvature (not linear)" } else { "no significant curvature" }
            )
        }
        Ok(f) => format!(
            "curvature not testable ({})",
            f.dropped.iter().filter(|d| d.0 == sq).map(|d| d.1.clone()).collect::<Vec<_>>().join("; ")
        ),
        Err(e) => format!("curvature not testable ({e})"),
    }
}

#[allow(clippy::too_many_arguments)]
fn report_md(
    store: &Store,
    rows: &[RunRow],
    all_rows: &[RunRow],
    status: &Status,
    sfit: &Result<Fit, String>,
    efit: &Result<Fit, String>,
    panel: &Panel,
    figs: &[Drawn],
    fig_errors: &[String],
) -> String {
    let spec = &store.spec;
    // The sigma_c claims read the runs the headline sigma_c fit uses: without the censored.
    let uncensored: Vec<RunRow> = rows.iter().filter(|r| !panel::is_censored(r)).cloned().collect();
    let mut o = String::new();
    let deck = spec.base_deck().ok();
    let _ = writeln!(o, "# Study `{}`: the paper's claims and our numbers\n", spec.name);
    // What ran, from the resolved study (the study file's description is the study as
    // written, before --realizations, --particles or --subset).
    let _ = writeln!(
        o,
        "As run: {} realizations of {} particles per sample, {} runs{}.\n",
        spec.realizations,
        deck.as_ref().map_or("?".to_string(), |d| d.sample.n_particles.to_string()),
        status.total,
        if spec.description.is_empty() {
            String::new()
        } else {
            format!("; the study file says: \"{}\"", spec.description)
        }
    );
    let _ = writeln!(
        o,
        "Runs: {} of {} complete, {} failed, {} pending. Axes: {}. Realizations: {} (seeds {}..={}, the same \
         in every combination).",
        status.done,
        status.total,
        status.failed.len(),
        status.pending.len(),
        spec.axes
            .iter()
            .map(|a| format!(
                "{} ({}) in {{{}}}",
                a.name,
                a.key,
                a.values.iter().map(|v| fmt_value(*v)).collect::<Vec<_>>().join(", ")
            ))
            .collect::<Vec<_>>()
            .join(", "),
        spec.realizations,
        spec.seed_base,
        spec.seed_base + u64::from(spec.realizations) - 1
    );
    if let Some(d) = &deck {
        let _ = writeln!(
            o,
            "\nBase deck: {} particles, box {:.1} x {:.1} um, {}, wall speed {} m/s, eps_max {}, {}, damping {}, \
             stress source {:?}; deck hash {}.",
            d.sample.n_particles,
            d.sample.box_width_m * 1e6,
            d.sample.box_height_m * 1e6,
            match d.loading.confinement {
                crate::deck::Confinement::Confined => "confined (side walls stay)",
                crate::deck::Confinement::Unconfined => "unconfined (side walls removed)",
            },
            d.loading.wall_speed_m_per_s,
            d.loading.eps_max,
            if d.loading.stop_below_peak_fraction > 0.0 {
                format!(
                    "early stop below {} of the peak for {} of strain",
                    d.loading.stop_below_peak_fraction, d.loading.stop_window_strain
                )
            } else {
                "no early stop (every curve to eps_max)".to_string()
            },
            d.damping().describe(),
            d.measure.stress_source,
            &d.hash()[..12]
        );
    }
    let at_end = rows.iter().filter(|r| r.peak_at_end_of_curve).count();
    if at_end > 0 {
        let _ = writeln!(
            o,
            "\n**Note:** in {at_end} of {} complete runs the stress was still rising at the end of the run: their \
             sigma_c is the last stress, a lower bound of the strength, not a peak: the sigma_c fits leave them out as \
             censored (the headline fit is also shown with them, see the panel).",
            rows.len()
        );
    }
    let limited: Vec<&RunRow> = rows.iter().filter(|r| r.stop == super::store::STOP_VALIDITY_LIMIT).collect();
    if !limited.is_empty() {
        let before_peak = limited.iter().filter(|r| r.peak_at_end_of_curve).count();
        let mut eps: Vec<f64> = limited.iter().map(|r| r.final_eps_yy).collect();
        eps.sort_by(f64::total_cmp);
        let _ = writeln!(
            o,
            "\n{} run(s) ended at the contact law's validity limit (an overlap beyond `watchdog.max_overlap_over_r_min` \
             R_min in a quasi-static state: one particle carrying the load; not a numerical blow-up) at eps {:.4} - \
             {:.4}; their curves up to the last good record are kept; their sigma_c may be below the strength (the curve \
             ended early; in {before_peak} of them the stress was still rising there), so the sigma_c fits leave them out \
             as censored (the headline fit is also shown with them, see the panel); the E fits keep them. Runs: {}.",
            limited.len(),
            eps[0],
            eps[eps.len() - 1],
            limited.iter().map(|r| r.id.as_str()).collect::<Vec<_>>().join(", ")
        );
    }
    let no_e = rows.iter().filter(|r| r.youngs_modulus_pa.is_none()).count();
    if no_e > 0 {
        let _ =
            writeln!(o, "\n{no_e} runs have no E (fewer than 2 points in the fit band); the E fit leaves them out.");
    }

    // Claims.
    let _ = writeln!(o, "\n## The paper's claims beside ours\n");
    let _ = writeln!(
        o,
        "Fits: the headline models (`[regression]`), ordinary least squares over the runs (one observation per run), \
         sigma_c in MPa, E in GPa, the axes as the deck has them (d_crit in R_max, k_t in k_r); the sigma_c claims \
         without the {} censored run(s) (peak at the end of the curve or stopped at the validity limit). Brackets: \
         95 % confidence intervals (Student's t). Marginal means: the mean over those runs at each value of the axis. \
         The other models: the regression panel below.\n",
        rows.len() - uncensored.len()
    );
    let _ = writeln!(o, "| claim of the paper | paper | ours | verdict |\n|---|---|---|---|");
    let terms = spec.regression_terms();
    let has = |n: &str| spec.axis_named(n).is_some();
    if let Ok(f) = sfit {
        for (axis, what) in
            [("d_crit", "sigma_c grows linearly with d_crit"), ("k_t", "sigma_c grows linearly with k_t")]
        {
            if !has(axis) {
                continue;
            }
            let m = marginal_means(&uncensored, axis, Quantity::SigmaC);
            let pts: Vec<(f64, f64)> = m.iter().map(|x| (x.0, x.1)).collect();
            let line = poly_fit(&pts, 1, spec.realizations)
                .map(|l| {
                    format!(
                        "line through the marginal means: slope {} MPa per unit, R^2 = {:.4}",
                        f4(l.coefficients[1].estimate),
                        l.r2
                    )
                })
                .unwrap_or_else(|| "line through the marginal means: needs 3 values".into());
            let _ = writeln!(
                o,
                "| {what} | linear increase (Fig. 4) | slope {} MPa per unit; {line}; marginal means {}; {} | {} |",
                coef_txt(f, axis),
                means_txt(&m),
                curvature(store, &uncensored, Quantity::SigmaC, &terms.sigma_c, axis),
                direction(f, axis)
            );
        }
        if has("mu") {
            let m = marginal_means(&uncensored, "mu", Quantity::SigmaC);
            let pts: Vec<(f64, f64)> = m.iter().map(|x| (x.0, x.1)).collect();
            let r2s = match (poly_fit(&pts, 1, 1), poly_fit(&pts, 2, 1)) {
                (Some(a), Some(b)) => format!("R^2 of the marginal means: linear {:.4}, quadratic {:.4}", a.r2, b.r2),
                _ => "marginal means: too few values for a quadratic".into(),
            };
            let verdict = match f.coef("mu^2") {
                Some(c) if c.significant() => "quadratic term significant",
                Some(_) => "quadratic term not significant (95 % CI contains 0)",
                None => "not tested (mu^2 not in the fit)",
            };
            let _ = writeln!(
                o,
                "| sigma_c depends quadratically on mu | quadratic (Fig. 4) | mu: {}; mu^2: {}; {r2s}; marginal means {} \
                 | {verdict}; mu: {} |",
                coef_txt(f, "mu"),
                coef_txt(f, "mu^2"),
                means_txt(&m),
                direction(f, "mu")
            );
        }
        let pct = |x: Option<f64>| x.map(|v| format!("{:.2} %", 100.0 * v)).unwrap_or("n/a".into());
        let with = panel.headline(Quantity::SigmaC, DataSet::Runs, true).and_then(|f| f.measures.as_ref());
        let means = panel.headline(Quantity::SigmaC, DataSet::Means, false).and_then(|f| f.measures.as_ref());
        let best = panel.best(Quantity::SigmaC).map(|b| {
            format!(
                "; the best model of the panel (`{}`, lowest LOO-CV MAPE on the runs): LOO-CV MAPE {}, MAPE on the runs {}",
                b.model,
                pct(b.measures.as_ref().map(|m| m.loo_mape)),
                pct(b.measures.as_ref().map(|m| m.mape_runs))
            )
        });
        let floor = panel.noise_floor.iter().find(|n| n.quantity == Quantity::SigmaC && !n.censored_included);
        let _ = writeln!(
            o,
            "| the sigma_c regression's error | {PAPER_REGRESSION_ERROR_PERCENT} % | the paper does not define its \
             measure; ours: MAPE on the runs (mean \\|y - yhat\\| / y) of the headline model, {:.2} %, R^2 = {:.4}, \
             n = {} (censored runs out; with them {}); fitted on the combination means, MAPE on the means {}{}; noise \
             floor (each run predicted by its combination's mean) {}; every measure of every model: the regression \
             panel below | {} |",
            100.0 * f.mean_relative_error,
            f.r2,
            f.n,
            pct(with.map(|m| m.mape_runs)),
            pct(means.map(|m| m.mape_means)),
            best.unwrap_or_default(),
            pct(floor.map(|n| n.mape_runs)),
            if 100.0 * f.mean_relative_error <= PAPER_REGRESSION_ERROR_PERCENT {
                "at or below the paper's"
            } else {
                "above the paper's"
            }
        );
    } else if let Err(e) = sfit {
        let _ = writeln!(o, "| sigma_c claims | | no fit: {e} | |");
    }
    match efit {
        Ok(f) => {
            for axis in ["d_crit", "k_t", "mu"] {
                if !has(axis) {
                    continue;
                }
                let m = marginal_means(rows, axis, Quantity::E);
                let _ = writeln!(
                    o,
                    "| E grows with {axis} | increasing, not quantified | slope {} GPa per unit; marginal means {} | {} |",
                    coef_txt(f, axis),
                    means_txt(&m),
                    direction(f, axis)
                );
            }
            // The realizations needed are read from the best-fitting E model of the panel.
            let (bf, bname) = match panel.best(Quantity::E) {
                Some(PanelFit { fit: Some(b), model, .. }) => (b, model.as_str()),
                _ => (f, panel::HEADLINE),
            };
            let need: Vec<String> = bf
                .coefficients
                .iter()
                .filter_map(|c| c.realizations_for_significance.map(|n| format!("{}: {n}", c.term)))
                .collect();
            let worst = bf.coefficients.iter().filter_map(|c| c.realizations_for_significance).max();
            let prec = pooled_cv(spec, rows, Quantity::E)
                .map(|(cv, k)| {
                    format!(
                        "scatter between realizations: coefficient of variation {:.1} % (rms over {k} combinations); \
                         a 95 % interval within {:.0} % of a combination's mean needs {} realizations",
                        100.0 * cv,
                        100.0 * PRECISION_TARGET,
                        realizations_for_precision(cv, PRECISION_TARGET)
                            .map(|n| n.to_string())
                            .unwrap_or("more than 100000".into())
                    )
                })
                .unwrap_or_else(|| "scatter between realizations: needs 2 realizations".into());
            let _ = writeln!(
                o,
                "| 5 realizations do not establish the dependence of E | not enough | realizations per combination at \
                 which each E coefficient's 95 % CI would exclude 0 (R (t SE / b)^2), in the best-fitting E model \
                 (`{bname}`, {}): {}; {prec} | {} |",
                panel::BEST_RULE,
                need.join(", "),
                match worst {
                    Some(n) if n <= u64::from(spec.realizations) => {
                        format!("{} realizations suffice for every term", spec.realizations)
                    }
                    Some(n) => format!("{} do not suffice; about {n} would", spec.realizations),
                    None => "not computable".into(),
                }
            );
        }
        Err(e) => {
            let _ = writeln!(o, "| E claims | | no fit: {e} | |");
        }
    }
    if let Some((cv, k)) = pooled_cv(spec, rows, Quantity::SigmaC) {
        let _ =
            writeln!(
            o,
            "\nsigma_c scatter between realizations: coefficient of variation {:.1} % (rms over {k} combinations); a \
             95 % interval within {:.0} % of a combination's mean needs {} realizations.",
            100.0 * cv,
            100.0 * PRECISION_TARGET,
            realizations_for_precision(cv, PRECISION_TARGET).map(|n| n.to_string()).unwrap_or("more than 100000".into())
        );
    }

    // The fits in full.
    for (name, fit) in [("sigma_c", sfit), ("E", efit)] {
        let _ = writeln!(o, "\n## Regression of {name}\n");
        match fit {
            Ok(f) => {
                let _ = writeln!(
                    o,
                    "{} = intercept + sum of the terms (the headline model, on the runs; sigma_c without the censored \
                     runs); n = {}, df = {}, R^2 = {:.4}, adjusted R^2 = {:.4}, rms residual {}, mean relative error \
                     (MAPE on the runs) {:.2} %, t(0.975, df) = {:.4}. Other models and measures: the regression \
                     panel.\n",
                    f.response,
                    f.n,
                    f.df,
                    f.r2,
                    f.adj_r2,
                    f4(f.rmse),
                    100.0 * f.mean_relative_error,
                    f.t_crit
                );
                tables::coefficient_table(&mut o, f, false);
                for (t, why) in &f.dropped {
                    let _ = writeln!(o, "\nTerm `{t}` left out: {why}.");
                }
            }
            Err(e) => {
                let _ = writeln!(o, "No fit: {e}.");
            }
        }
    }

    panel_md::panel_md(&mut o, panel);

    // Figures.
    let _ = write!(o, "\n{}", super::eforms::section(spec, all_rows).trim_end());
    let _ = write!(o, "\n\n{}\n", super::quasistatic::section(all_rows).trim_end());
    let _ = writeln!(o, "\n## Figures\n");
    if figs.is_empty() {
        let _ = writeln!(o, "No figure could be drawn yet.");
    }
    for d in figs {
        let _ = writeln!(o, "* **{}**: {}.", d.name, d.caption);
        for p in d.files.iter().filter(|p| p.extension().is_some_and(|e| e == "png")) {
            let rel = p.strip_prefix(&store.dir).unwrap_or(p);
            let _ = writeln!(o, "\n  ![{}]({})", d.name, rel.display());
        }
    }
    if spec.figure2.is_some() && !figs.iter().any(|d| d.name == "fig2") {
        let id = figures::figure2_run(spec).map(|x| x.0).unwrap_or_default();
        let _ = writeln!(o, "* **fig2**: not drawn: its run `{id}` is not complete (or has no frames) in this folder.");
    }
    for e in fig_errors {
        let _ = writeln!(o, "* figure error: {e}");
    }

    // Time and machines.
    let _ = writeln!(o, "\n## Wall time, backend, device\n");
    let sessions = store.sessions();
    let total: f64 = sessions.iter().map(|s| s.wall_s).sum();
    let _ = writeln!(
        o,
        "Sum of the complete runs' wall times: {:.1} s ({:.2} h). Sessions (`bdem study run` invocations and \
         shards): {}, their wall times add up to {:.1} s{}.\n",
        status.run_wall_s,
        status.run_wall_s / 3600.0,
        sessions.len(),
        total,
        if sessions.iter().any(|s| s.shard.is_some()) { " (shards may have run at the same time)" } else { "" }
    );
    if !sessions.is_empty() {
        let _ = writeln!(o, "| session | backend | device | host | shard | runs done / planned | failed | wall (s) |");
        let _ = writeln!(o, "|---|---|---|---|---|---|---|---|");
        for s in &sessions {
            let _ = writeln!(o, "{}", session_row(s));
        }
    }
    time_use(&mut o, &sessions);
    let backends: std::collections::BTreeSet<&str> = rows.iter().map(|r| r.backend.as_str()).collect();
    let _ = writeln!(o, "\nBackends of the complete runs: {}.", backends.into_iter().collect::<Vec<_>>().join(", "));
    if !status.failed.is_empty() {
        let _ = writeln!(o, "\n## Failed runs\n");
        for f in &status.failed {
            let _ = writeln!(o, "* `{}`: {}", f.id, f.error.replace('\n', " "));
        }
    }
    let _ = writeln!(o, "\nTables: `results.csv` (one row per run), `regression.json` (the fits).");
    o
}

/// "Where the time goes" from the sessions' batch timings (batched backends): per worker,
/// the CPU preparation, the device's setup, run and finish, the rate during the run.
fn time_use(o: &mut String, sessions: &[Session]) {
    use crate::study::runner::BatchTiming;
    let batches: Vec<&BatchTiming> = sessions.iter().flat_map(|s| &s.batches).collect();
    if batches.is_empty() {
        return;
    }
    let mut workers: Vec<&str> = batches.iter().map(|b| b.worker.as_str()).collect();
    workers.sort_unstable();
    workers.dedup();
    let _ = writeln!(o, "\n### Where the time goes (batches)\n");
    let _ = writeln!(
        o,
        "| worker | segments | most samples at once | CPU preparation (s) | device setup (s) | device run (s) | \
         finish (s) | checkpoints (s) | material particle-steps | particle-steps/s in the run | largest segment's \
         device memory (MiB) |"
    );
    let _ = writeln!(o, "|---|---|---|---|---|---|---|---|---|---|---|");
    let sum = |v: &[&BatchTiming], f: &dyn Fn(&BatchTiming) -> f64| v.iter().map(|b| f(b)).sum::<f64>();
    let mut busy = 0.0;
    for w in &workers {
        let v: Vec<&BatchTiming> = batches.iter().copied().filter(|b| b.worker == *w).collect();
        let (prep, setup, run, fin) =
            (sum(&v, &|b| b.prep_s), sum(&v, &|b| b.setup_s), sum(&v, &|b| b.run_s), sum(&v, &|b| b.finish_s));
        let ck = sum(&v, &|b| b.checkpoint_s);
        let ps = sum(&v, &|b| b.material_particle_steps as f64);
        busy += setup + run + fin;
        let _ = writeln!(
            o,
            "| {w} | {} | {} | {prep:.1} | {setup:.1} | {run:.1} | {fin:.1} | {ck:.1} | {ps:.3e} | {:.3e} | {:.0} |",
            v.len(),
            v.iter().map(|b| b.samples).max().unwrap_or(0),
            ps / run.max(1e-9),
            v.iter().map(|b| b.device_bytes).max().unwrap_or(0) as f64 / (1024.0 * 1024.0)
        );
    }
    let wall: f64 = sessions.iter().filter(|s| !s.batches.is_empty()).map(|s| s.wall_s).sum();
    let _ = writeln!(
        o,
        "\nThe devices were busy (setup, run, finish) {busy:.1} s in all, over {} worker(s), in sessions of {wall:.1} s \
         wall together; the preparation ran on the CPU cores beside the devices, except the first chunk's of each \
         session, which the devices waited for. A row counts the device's segments (sessions before 2026-12-23: its \
         batches, each the sum of its segments).",
        workers.len()
    );
    // The setup's parts, where the sessions recorded them (since 2026-12-23).
    let split = |b: &BatchTiming| {
        let t = &b.setup_split;
        [t.context_s, t.plan_s, t.load_s, t.upload_s, t.graph_s]
    };
    if batches.iter().any(|b| split(b).iter().any(|&x| x > 0.0)) {
        let _ = writeln!(
            o,
            "\nDevice setup by part (s), batch by batch in the order they ended: context, host plan, module load \
             (NVRTC or the PTX cache, then the driver), upload, step graph.\n"
        );
        let _ = writeln!(o, "| worker | samples | context | host plan | module load | upload | step graph |");
        let _ = writeln!(o, "|---|---|---|---|---|---|---|");
        for b in batches.iter().filter(|b| split(b).iter().any(|&x| x > 0.0)) {
            let p = split(b);
            let _ = writeln!(
                o,
                "| {} | {} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} |",
                b.worker, b.samples, p[0], p[1], p[2], p[3], p[4]
            );
        }
    }
}

fn session_row(s: &Session) -> String {
    format!(
        "| {} | {} | {} | {} | {} | {} / {} | {} | {:.1} |",
        s.id,
        s.backend,
        s.device,
        s.host,
        s.shard.map(|x| x.to_string()).unwrap_or("-".into()),
        s.runs_done,
        s.runs_planned,
        s.runs_failed,
        s.wall_s
    )
}

#[cfg(test)]
mod tests;
