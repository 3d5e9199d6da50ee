//! The regression panel's section of `report.md`: one table per quantity (a row per model
//! x data set, every error measure), the noise floor, the best model, the measures near
//! the paper's 4.83 %, and every fit's coefficients.

use crate::study::regression::panel::{self, DataSet, Panel};
use crate::study::spec::{Quantity, ResponseScale};
use std::fmt::Write;

fn pc(x: f64) -> String {
    if x.is_finite() {
        format!("{:.2} %", 100.0 * x)
    } else {
        "n/a".into()
    }
}

/// The regression panel: one table per quantity (a row per model x data set), the noise
/// floor, the best model, which measures land near the paper's 4.83 %, and every fit's
/// coefficients.
pub(super) fn panel_md(o: &mut String, p: &Panel) {
    let _ = writeln!(o, "\n## Regression panel\n");
    let _ = writeln!(
        o,
        "Every model of `[regression]` (`headline`: its `sigma_c` and `e` terms, the paper's wording in the paper \
         study; then the `[[regression.panel]]` models), each fitted by least squares on the runs (one observation \
         per run) and on the combination means (the mean over the realizations of each combination as one \
         observation). sigma_c fits leave out the censored runs (peak at the end of the curve or stopped at the \
         validity limit: sigma_c a lower bound); the headline sigma_c model is also fitted with them. E fits use \
         every run with an E. A log model fits ln y; runs with y <= 0 cannot be and are counted. Measures, all on y \
         itself (sigma_c in MPa, E in GPa; for a log model {}): R^2 on y; MAPE = mean \\|y - yhat\\| / \\|y\\| over \
         the runs and over the combination means, whichever data the model was fitted on; RMS / mean and RMS / range \
         of the residuals over the fit's own observations; 1 - R^2; LOO-CV MAPE: each of the fit's observations \
         predicted by the fit without it (closed form, e_i / (1 - h_ii) on the fitted scale). Where every \
         combination has the same number of runs (a balanced design), least squares on the runs and on the means give \
         the same coefficients, so their MAPE columns agree; R^2, the RMS ratios and LOO-CV are over each fit's own \
         observations and differ.\n",
        p.retransformation
    );
    for q in [Quantity::SigmaC, Quantity::E] {
        let _ = writeln!(o, "### {}\n", q.label());
        let _ = writeln!(
            o,
            "| model | response | data | censored | n | left out (censored, y <= 0, missing) | R^2 | MAPE runs | \
             MAPE means | RMS / mean | RMS / range | 1 - R^2 | LOO-CV MAPE |"
        );
        let _ = writeln!(o, "|---|---|---|---|---|---|---|---|---|---|---|---|---|");
        for f in p.fits.iter().filter(|f| f.quantity == q) {
            let head = format!(
                "| {} | {} | {} | {} | {} | {}, {}, {} |",
                f.model,
                match f.response {
                    ResponseScale::Linear => "y",
                    ResponseScale::Log => "ln y",
                },
                match f.data {
                    DataSet::Runs => "runs",
                    DataSet::Means => "means",
                },
                if f.censored_included { "in" } else { "out" },
                f.n(),
                f.excluded_censored,
                f.excluded_nonpositive,
                f.excluded_missing
            );
            match &f.measures {
                Some(m) => {
                    let errs: Vec<String> = m.errors().iter().map(|e| pc(e.1)).collect();
                    let _ = writeln!(o, "{head} {:.4} | {} |", m.r2, errs.join(" | "));
                }
                None => {
                    let _ = writeln!(
                        o,
                        "{head} no fit: {} | | | | | | |",
                        f.error.as_deref().unwrap_or("").replace('|', "/")
                    );
                }
            }
        }
        for n in p.noise_floor.iter().filter(|n| n.quantity == q) {
            let _ = writeln!(
                o,
                "\nNoise floor{}: each run predicted by its combination's mean, MAPE {} over {} runs of {} \
                 combinations with at least 2 runs.",
                match (q, n.censored_included) {
                    (Quantity::SigmaC, false) => " (censored runs out)",
                    (Quantity::SigmaC, true) => " (censored runs in)",
                    _ => "",
                },
                pc(n.mape_runs),
                n.runs,
                n.combinations
            );
        }
        match p.best.iter().find(|b| b.quantity == q) {
            Some(b) => {
                let _ = writeln!(
                    o,
                    "\nBest model ({}): `{}`, LOO-CV MAPE {}; the realizations-needed estimates of the claims \
                     table are read from it.",
                    p.best_rule,
                    b.model,
                    pc(b.loo_mape)
                );
            }
            None => {
                let _ = writeln!(o, "\nBest model: none (no fit on the runs has a LOO-CV MAPE).");
            }
        }
        let _ = writeln!(o);
    }
    let _ = writeln!(
        o,
        "The paper gives its regression's error as {} % without saying what it measures. Our measures within a \
         factor {} of it ([{:.2} %, {:.3} %]): {}.\n",
        p.paper_error_percent,
        panel::NEAR_FACTOR,
        p.paper_band_percent.0,
        p.paper_band_percent.1,
        if p.near_paper.is_empty() {
            "none".to_string()
        } else {
            p.near_paper
                .iter()
                .map(|n| format!("{} {} {} = {:.2} %", n.quantity.label(), n.what, n.measure, n.percent))
                .collect::<Vec<_>>()
                .join("; ")
        }
    );
    let _ = writeln!(o, "### Coefficients of the panel\n");
    for f in &p.fits {
        let Some(fit) = &f.fit else { continue };
        let _ = writeln!(
            o,
            "**{} {}** ({} = intercept + {}; n = {}, df = {}, R^2 of the fitted scale {:.4}):\n",
            f.quantity.label(),
            panel::describe(f),
            fit.response,
            fit.coefficients[1..].iter().map(|c| c.term.as_str()).collect::<Vec<_>>().join(" + "),
            fit.n,
            fit.df,
            fit.r2
        );
        super::tables::coefficient_table(o, fit, true);
        for (t, why) in &fit.dropped {
            let _ = writeln!(o, "\nTerm `{t}` left out: {why}.");
        }
        let _ = writeln!(o);
    }
}
