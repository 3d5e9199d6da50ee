//! The regression panel: every model of `[regression]` (the headline sigma_c and E models
//! and the `[[regression.panel]]` ones) fitted side by side, each on the runs and on the
//! combination means, with the same error measures, so that no single number stands for
//! "the regression's error".
//!
//! * **Observations.** On the runs: one observation per run. On the means: one per
//!   combination of axis values, the mean of the response over its realizations.
//! * **Censored runs.** A run whose maximum is the last point of its curve
//!   ([`RunRow::peak_at_end_of_curve`]) or that stopped at the contact law's validity
//!   limit ([`STOP_VALIDITY_LIMIT`]) has a sigma_c that is a lower bound of its strength:
//!   sigma_c fits leave them out, and the headline sigma_c model is also fitted with them.
//!   E is measured in the elastic band at the start of the curve, which the end of the
//!   curve does not bound, so E fits use every run with an E.
//! * **Log response.** ln y is fitted; runs with y <= 0 or not finite cannot be and are
//!   left out and counted ([`PanelFit::excluded_nonpositive`]). Every error measure is
//!   computed on y itself with yhat = exp(prediction): the plain back-transform, which
//!   estimates the median of y, not its mean (no smearing correction: the comparison is
//!   with the data's own relative errors, and the shift of a smearing factor is the same
//!   for every run).
//! * **Measures** ([`Measures`], fractions, not percent): R^2 and 1 - R^2 on y, the mean
//!   absolute percentage error (MAPE, mean |y - yhat| / |y|) over the runs and over the
//!   combination means (whichever data the model was fitted on), the rms residual over the
//!   mean and over the range of y, and the leave-one-out cross-validated MAPE (each
//!   observation predicted by the fit without it, in closed form: e_i / (1 - h_ii)).
//! * **Noise floor** ([`NoiseFloor`]): each run predicted by its combination's mean (the
//!   best any model of the axes can do on the runs): the MAPE of the runs of
//!   combinations with at least 2 runs.
//! * **Best model** ([`Best`]): per quantity, the lowest leave-one-out MAPE among the fits
//!   on the runs without the censored ones (cross-validated, so extra terms are not
//!   rewarded for fitting noise).

use super::{design, estimable, ols, parse_terms, response, Fit, RegressionError};
use crate::study::spec::{ModelSpec, Quantity, ResponseScale, StudySpec};
use crate::study::store::{RunRow, STOP_VALIDITY_LIMIT};
use serde::Serialize;
use std::collections::BTreeMap;

/// The paper's error of its sigma_c regression (%), which the paper does not define.
pub const PAPER_ERROR_PERCENT: f64 = 4.83;

/// A measure "lands near" the paper's error when it is within this factor of it.
pub const NEAR_FACTOR: f64 = 1.5;

/// Name of the headline models (the `sigma_c` and `e` terms of `[regression]`).
pub const HEADLINE: &str = "headline";

/// How [`Best`] is chosen.
pub const BEST_RULE: &str =
    "lowest leave-one-out cross-validated MAPE on the runs (censored runs excluded), per quantity";

/// How a log response is turned back into y.
pub const RETRANSFORMATION: &str = "yhat = exp(prediction of ln y), the plain back-transform (the median of a \
     lognormal y, no smearing correction); every error measure of a log model is computed on y itself";

/// Whether a run's sigma_c is censored (a lower bound): its maximum is the end of its
/// curve, or it stopped at the validity limit.
pub fn is_censored(row: &RunRow) -> bool {
    row.peak_at_end_of_curve || row.stop == STOP_VALIDITY_LIMIT
}

/// What a fit's observations are.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum DataSet {
    /// One observation per run.
    Runs,
    /// One observation per combination: the mean over its realizations.
    Means,
}

/// One combination of axis values among the selected runs.
#[derive(Clone, Debug)]
pub struct Combination<'a> {
    /// Its first run (all its runs have the same axis values).
    pub rep: &'a RunRow,
    /// Mean response over its runs.
    pub mean: f64,
    /// Its runs.
    pub runs: usize,
}

/// The runs a fit uses, their responses and their combinations.
#[derive(Clone, Debug, Default)]
pub struct Selection<'a> {
    /// The runs, in the order given.
    pub rows: Vec<&'a RunRow>,
    /// Their responses (MPa or GPa).
    pub y: Vec<f64>,
    /// Index into `combos` of each run.
    pub combo_of: Vec<usize>,
    /// The combinations, in order of their first run.
    pub combos: Vec<Combination<'a>>,
    /// Runs without the response (no E, or not finite).
    pub excluded_missing: usize,
    /// Censored runs left out.
    pub excluded_censored: usize,
    /// Runs left out of a log fit because the response is <= 0.
    pub excluded_nonpositive: usize,
}

/// The runs of `rows` with a finite `q`; without the censored ones for sigma_c unless
/// `include_censored`; only y > 0 if `positive` (a log response).
pub fn select<'a>(
    spec: &StudySpec,
    rows: &'a [RunRow],
    q: Quantity,
    include_censored: bool,
    positive: bool,
) -> Selection<'a> {
    let mut s = Selection::default();
    let mut index: BTreeMap<Vec<u64>, usize> = BTreeMap::new();
    let mut sums: Vec<f64> = Vec::new();
    for r in rows {
        let Some(y) = response(r, q).filter(|y| y.is_finite()) else {
            s.excluded_missing += 1;
            continue;
        };
        if q == Quantity::SigmaC && !include_censored && is_censored(r) {
            s.excluded_censored += 1;
            continue;
        }
        if positive && y <= 0.0 {
            s.excluded_nonpositive += 1;
            continue;
        }
        let key: Vec<u64> = spec.axes.iter().map(|a| r.value(&a.name).to_bits()).collect();
        let c = *index.entry(key).or_insert_with(|| {
            s.combos.push(Combination { rep: r, mean: 0.0, runs: 0 });
            sums.push(0.0);
            s.combos.len() - 1
        });
        s.combos[c].runs += 1;
        sums[c] += y;
        s.rows.push(r);
        s.y.push(y);
        s.combo_of.push(c);
    }
    for (c, sum) in s.combos.iter_mut().zip(sums) {
        c.mean = sum / c.runs as f64;
    }
    s
}

/// The error measures of a fit, as fractions (0.05 = 5 %), all on y itself (for a log
/// response, yhat = exp(prediction)). NaN where not computable.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Measures {
    /// 1 - sum (y - yhat)^2 / sum (y - mean y)^2 over the fit's own observations.
    pub r2: f64,
    /// mean |y - yhat| / |y| over the runs (y = 0 skipped).
    pub mape_runs: f64,
    /// mean |ybar - yhat| / |ybar| over the combination means.
    pub mape_means: f64,
    /// rms of y - yhat over the fit's observations, over their mean.
    pub rms_over_mean: f64,
    /// rms of y - yhat over the fit's observations, over their range (max - min).
    pub rms_over_range: f64,
    /// 1 - R^2.
    pub one_minus_r2: f64,
    /// Leave-one-out cross-validated MAPE over the fit's observations: each predicted by
    /// the fit without it (on the fitted scale z - e / (1 - h), then back to y).
    pub loo_mape: f64,
}

impl Measures {
    /// (name, value) of the error measures, in the order of the tables.
    pub fn errors(&self) -> [(&'static str, f64); 6] {
        [
            ("MAPE runs", self.mape_runs),
            ("MAPE means", self.mape_means),
            ("RMS / mean", self.rms_over_mean),
            ("RMS / range", self.rms_over_range),
            ("1 - R^2", self.one_minus_r2),
            ("LOO-CV MAPE", self.loo_mape),
        ]
    }
}

/// One model fitted on one data set.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PanelFit {
    /// The model's name ([`HEADLINE`] for the `[regression]` terms).
    pub model: String,
    /// What is fitted.
    pub quantity: Quantity,
    /// Linear or log response.
    pub response: ResponseScale,
    /// The terms asked for.
    pub terms: Vec<String>,
    /// Runs or combination means.
    pub data: DataSet,
    /// Whether censored runs are in (only ever true for a headline sigma_c fit).
    pub censored_included: bool,
    /// Runs behind the fit.
    pub runs: usize,
    /// Combinations behind the fit.
    pub combinations: usize,
    /// See [`Selection`].
    pub excluded_missing: usize,
    /// See [`Selection`].
    pub excluded_censored: usize,
    /// See [`Selection`].
    pub excluded_nonpositive: usize,
    /// The least-squares fit (of ln y for a log response), if it could be made.
    pub fit: Option<Fit>,
    /// Why not.
    pub error: Option<String>,
    /// The error measures, with the fit.
    pub measures: Option<Measures>,
}

impl PanelFit {
    /// Observations of the fit (runs or combinations).
    pub fn n(&self) -> usize {
        match self.data {
            DataSet::Runs => self.runs,
            DataSet::Means => self.combinations,
        }
    }
}

fn mean(v: &[f64]) -> f64 {
    if v.is_empty() {
        f64::NAN
    } else {
        v.iter().sum::<f64>() / v.len() as f64
    }
}

fn mape(pairs: impl Iterator<Item = (f64, f64)>) -> f64 {
    let v: Vec<f64> = pairs.filter(|p| p.0 != 0.0).map(|(y, yhat)| ((y - yhat) / y).abs()).collect();
    mean(&v)
}

/// Fits `model` on `data` of the selected runs.
pub fn fit_model(spec: &StudySpec, sel: &Selection, model: &ModelSpec, data: DataSet, include: bool) -> PanelFit {
    let mut out = PanelFit {
        model: model.name.clone(),
        quantity: model.quantity,
        response: model.response,
        terms: model.terms.clone(),
        data,
        censored_included: include,
        runs: sel.rows.len(),
        combinations: sel.combos.len(),
        excluded_missing: sel.excluded_missing,
        excluded_censored: sel.excluded_censored,
        excluded_nonpositive: sel.excluded_nonpositive,
        fit: None,
        error: None,
        measures: None,
    };
    match fit_and_measure(spec, sel, model, data) {
        Ok((f, m)) => {
            out.fit = Some(f);
            out.measures = Some(m);
        }
        Err(e) => out.error = Some(e.to_string()),
    }
    out
}

fn fit_and_measure(
    spec: &StudySpec,
    sel: &Selection,
    model: &ModelSpec,
    data: DataSet,
) -> Result<(Fit, Measures), RegressionError> {
    let log = model.response == ResponseScale::Log;
    let to_z = |y: f64| if log { y.ln() } else { y };
    let back = |z: f64| if log { z.exp() } else { z };
    let (obs_rows, y_obs): (Vec<&RunRow>, Vec<f64>) = match data {
        DataSet::Runs => (sel.rows.clone(), sel.y.clone()),
        DataSet::Means => (sel.combos.iter().map(|c| c.rep).collect(), sel.combos.iter().map(|c| c.mean).collect()),
    };
    let z: Vec<f64> = y_obs.iter().map(|&y| to_z(y)).collect();
    let terms = parse_terms(&model.terms)?;
    let (kept, dropped) = estimable(&terms, &obs_rows);
    let (names, cols) = design(&kept, &obs_rows);
    let label = match (log, model.quantity) {
        (false, q) => q.label().to_string(),
        (true, Quantity::SigmaC) => "ln sigma_c (sigma_c in MPa)".to_string(),
        (true, Quantity::E) => "ln E (E in GPa)".to_string(),
    };
    let mut f = ols(&label, &names, &cols, &z, spec.realizations)?;
    f.dropped = dropped;
    let predict = |r: &RunRow| -> f64 {
        let b = &f.coefficients;
        back(b[0].estimate + kept.iter().zip(&b[1..]).map(|(t, c)| c.estimate * t.eval(|a| r.value(a))).sum::<f64>())
    };
    let yhat_combo: Vec<f64> = sel.combos.iter().map(|c| predict(c.rep)).collect();
    let mape_runs = mape(sel.y.iter().zip(&sel.combo_of).map(|(&y, &c)| (y, yhat_combo[c])));
    let mape_means = mape(sel.combos.iter().zip(&yhat_combo).map(|(c, &p)| (c.mean, p)));
    let yhat_obs: Vec<f64> = f.fitted.iter().map(|&z| back(z)).collect();
    let ybar = mean(&y_obs);
    let rss: f64 = y_obs.iter().zip(&yhat_obs).map(|(y, p)| (y - p) * (y - p)).sum();
    let tss: f64 = y_obs.iter().map(|y| (y - ybar) * (y - ybar)).sum();
    let r2 = if tss > 0.0 { 1.0 - rss / tss } else { f64::NAN };
    let rms = (rss / y_obs.len() as f64).sqrt();
    let (lo, hi) = y_obs.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &y| (a.min(y), b.max(y)));
    // An observation with leverage 1 fixes its own fitted value: no prediction without it.
    let loo_mape = if f.leverage.iter().any(|&h| 1.0 - h < 1e-10) {
        f64::NAN
    } else {
        mape((0..z.len()).map(|i| (y_obs[i], back(z[i] - (z[i] - f.fitted[i]) / (1.0 - f.leverage[i])))))
    };
    let m = Measures {
        r2,
        mape_runs,
        mape_means,
        rms_over_mean: rms / ybar,
        rms_over_range: if hi > lo { rms / (hi - lo) } else { f64::NAN },
        one_minus_r2: 1.0 - r2,
        loo_mape,
    };
    Ok((f, m))
}

/// Each run predicted by its combination's mean.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct NoiseFloor {
    /// The quantity.
    pub quantity: Quantity,
    /// Whether censored runs are in.
    pub censored_included: bool,
    /// MAPE of the runs against their combination's mean (fraction).
    pub mape_runs: f64,
    /// Runs counted (those of combinations with at least 2 runs).
    pub runs: usize,
    /// Combinations counted.
    pub combinations: usize,
}

/// The noise floor of the selected runs.
pub fn noise_floor(sel: &Selection, q: Quantity, include: bool) -> NoiseFloor {
    let keep: Vec<usize> = (0..sel.rows.len()).filter(|&i| sel.combos[sel.combo_of[i]].runs >= 2).collect();
    NoiseFloor {
        quantity: q,
        censored_included: include,
        mape_runs: mape(keep.iter().map(|&i| (sel.y[i], sel.combos[sel.combo_of[i]].mean))),
        runs: keep.len(),
        combinations: sel.combos.iter().filter(|c| c.runs >= 2).count(),
    }
}

/// The best model of a quantity ([`BEST_RULE`]).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Best {
    /// The quantity.
    pub quantity: Quantity,
    /// Index into [`Panel::fits`].
    pub fit: usize,
    /// The model's name.
    pub model: String,
    /// Its leave-one-out MAPE on the runs (fraction).
    pub loo_mape: f64,
}

/// A measure within [`NEAR_FACTOR`] of the paper's error.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct NearPaper {
    /// The fit it belongs to ("model / data / censored ..."), or "noise floor".
    pub what: String,
    /// The quantity.
    pub quantity: Quantity,
    /// The measure's name.
    pub measure: String,
    /// Its value (%).
    pub percent: f64,
}

/// The whole panel (what `regression.json` holds under `panel`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Panel {
    /// Every fit: per model, on the runs and on the means (the headline sigma_c model
    /// also with the censored runs).
    pub fits: Vec<PanelFit>,
    /// Per quantity (sigma_c with and without the censored runs).
    pub noise_floor: Vec<NoiseFloor>,
    /// Per quantity that has a fit.
    pub best: Vec<Best>,
    /// How the best is chosen.
    pub best_rule: &'static str,
    /// How a log response is turned back.
    pub retransformation: &'static str,
    /// The paper's error (%).
    pub paper_error_percent: f64,
    /// The band within [`NEAR_FACTOR`] of it (%).
    pub paper_band_percent: (f64, f64),
    /// The measures in that band.
    pub near_paper: Vec<NearPaper>,
}

impl Panel {
    /// The best fit of `q`.
    pub fn best(&self, q: Quantity) -> Option<&PanelFit> {
        self.best.iter().find(|b| b.quantity == q).map(|b| &self.fits[b.fit])
    }

    /// A headline fit.
    pub fn headline(&self, q: Quantity, data: DataSet, include: bool) -> Option<&PanelFit> {
        self.fits
            .iter()
            .find(|f| f.model == HEADLINE && f.quantity == q && f.data == data && f.censored_included == include)
    }
}

/// Short description of a fit for tables and lists.
pub fn describe(f: &PanelFit) -> String {
    format!(
        "{} / {} / {}",
        f.model,
        match f.data {
            DataSet::Runs => "runs",
            DataSet::Means => "means",
        },
        if f.censored_included { "censored in" } else { "censored out" }
    )
}

/// The models of a study: the headline sigma_c and E models (linear response, the
/// `[regression]` terms or every axis linear) and the `[[regression.panel]]` ones.
pub fn models(spec: &StudySpec) -> Vec<ModelSpec> {
    let r = spec.regression_terms();
    let mut v = vec![
        ModelSpec {
            name: HEADLINE.into(),
            quantity: Quantity::SigmaC,
            response: ResponseScale::Linear,
            terms: r.sigma_c,
        },
        ModelSpec { name: HEADLINE.into(), quantity: Quantity::E, response: ResponseScale::Linear, terms: r.e },
    ];
    v.extend(r.panel);
    v
}

/// Fits every model of the study on `rows` (see the module doc).
pub fn build_panel(spec: &StudySpec, rows: &[RunRow]) -> Panel {
    let mut fits = Vec::new();
    for m in models(spec) {
        let both = m.name == HEADLINE && m.quantity == Quantity::SigmaC;
        for include in if both { vec![false, true] } else { vec![false] } {
            let sel = select(spec, rows, m.quantity, include, m.response == ResponseScale::Log);
            for data in [DataSet::Runs, DataSet::Means] {
                fits.push(fit_model(spec, &sel, &m, data, include));
            }
        }
    }
    let noise_floor = vec![
        noise_floor(&select(spec, rows, Quantity::SigmaC, false, false), Quantity::SigmaC, false),
        noise_floor(&select(spec, rows, Quantity::SigmaC, true, false), Quantity::SigmaC, true),
        noise_floor(&select(spec, rows, Quantity::E, false, false), Quantity::E, false),
    ];
    let mut best = Vec::new();
    for q in [Quantity::SigmaC, Quantity::E] {
        let mut pick: Option<(usize, f64)> = None;
        for (i, f) in fits.iter().enumerate() {
            let Some(m) = &f.measures else { continue };
            if f.quantity == q
                && f.data == DataSet::Runs
                && !f.censored_included
                && m.loo_mape.is_finite()
                && pick.is_none_or(|(_, l)| m.loo_mape < l)
            {
                pick = Some((i, m.loo_mape));
            }
        }
        if let Some((i, l)) = pick {
            best.push(Best { quantity: q, fit: i, model: fits[i].model.clone(), loo_mape: l });
        }
    }
    let band = (PAPER_ERROR_PERCENT / NEAR_FACTOR, PAPER_ERROR_PERCENT * NEAR_FACTOR);
    let inside = |p: f64| p >= band.0 - 1e-12 && p <= band.1 + 1e-12;
    let mut near_paper = Vec::new();
    for f in &fits {
        let Some(m) = &f.measures else { continue };
        for (name, v) in m.errors() {
            if inside(100.0 * v) {
                near_paper.push(NearPaper {
                    what: describe(f),
                    quantity: f.quantity,
                    measure: name.into(),
                    percent: 100.0 * v,
                });
            }
        }
    }
    for n in &noise_floor {
        if inside(100.0 * n.mape_runs) {
            near_paper.push(NearPaper {
                what: format!("noise floor / {}", if n.censored_included { "censored in" } else { "censored out" }),
                quantity: n.quantity,
                measure: "MAPE runs".into(),
                percent: 100.0 * n.mape_runs,
            });
        }
    }
    Panel {
        fits,
        noise_floor,
        best,
        best_rule: BEST_RULE,
        retransformation: RETRANSFORMATION,
        paper_error_percent: PAPER_ERROR_PERCENT,
        paper_band_percent: band,
        near_paper,
    }
}
