//! The CI study: a small version of the paper's experiment, run through `bdem study run`,
//! and the directions the paper reports.
//!
//! Study: the `paper` study (its base: unconfined, every curve to eps = 0.1) at 300
//! particles (the `small` preset's size and box), 2 realizations (seeds 1 and 2), the
//! extreme values of d_crit {0.01, 0.07} R_max and k_t {0.1, 1} k_r, and mu in {0, 0.3}:
//! 16 runs, about 50 s on 2 cores. A run that reaches the contact law's validity limit
//! (at this size the strongest corner can: one particle proud of the top surface carries
//! the load) is kept with its curve up to there (`stop = validity_limit`), as the full
//! study keeps it.
//!
//! Claims asserted (paper, abstract): sigma_c increases with d_crit and with k_t; E does
//! not decrease with d_crit, k_t or mu. Each is tested on the 8 pairs of runs that differ only in that
//! parameter (same other values, same seed), with these margins:
//!
//! * sigma_c increases: the mean paired difference exceeds 2 standard errors of the mean
//!   (the one-sided 95 % point of Student's t with 7 degrees of freedom is 1.89), and the
//!   mean at the high value is at least 1.2 x the mean at the low value (the paper's Fig.
//!   4 shows several-fold changes between these extremes, so 20 % is a floor well below
//!   the claim, not a tuned number);
//! * E does not decrease: the mean paired difference is above -2 standard errors (no
//!   decrease that stands out of the realization scatter), and the mean at the high value
//!   is at least 0.9 x the mean at the low value (so scatter cannot hide a large
//!   decrease).
//!
//! The engine is deterministic, so the margins are not there for run-to-run noise: they
//! are for the sample-to-sample scatter of 2 realizations of 300 particles, so that a
//! legitimate change of the engine that reshuffles the samples does not flip the test
//! while a change that reverses a trend does. (Confined, the study's earlier base, E fell
//! with mu at this size; unconfined it rises, 1.9 -> 7.4 GPa from mu 0 to 0.3, measured
//! 2026-12-15.) sigma_c versus mu is not asserted: the paper's claim there is a quadratic
//! shape, which two values of mu cannot show.
//!
//! The claim table of this study's report.md (the section "The paper's claims beside
//! ours", to the next section) is an insta snapshot
//! (`tests/snapshots/study_ci__claim_table.snap`, README "Snapshots"): the engine and the
//! study are deterministic, so any change of a number or a word there shows as a diff to
//! review. It holds no path, timing or date (those are in other sections).

use bdem::study::results::{ResultsRow, ResultsTable};
use std::collections::HashMap;
use std::process::Command;

/// The value of `axis`, or of the seed, in a row of results.csv.
fn key_value(r: &ResultsRow, axis: &str) -> f64 {
    if axis == "seed" {
        r.seed as f64
    } else {
        r.axis(axis).unwrap_or_else(|| panic!("no axis {axis}"))
    }
}

/// (mean paired difference, its standard error, mean at low, mean at high) of `q` between
/// the two values of `axis`, pairing runs equal in every other axis and the seed.
fn paired(t: &ResultsTable, axis: &str, q: fn(&ResultsRow) -> f64) -> (f64, f64, f64, f64, usize) {
    let others: Vec<&str> = ["d_crit", "k_t", "mu", "seed"].into_iter().filter(|a| *a != axis).collect();
    let mut values: Vec<f64> = t.rows.iter().map(|r| key_value(r, axis)).collect();
    values.sort_by(f64::total_cmp);
    values.dedup();
    assert_eq!(values.len(), 2, "{axis}: two values");
    let mut by_key: HashMap<String, [Option<f64>; 2]> = HashMap::new();
    for r in &t.rows {
        let key: Vec<String> = others.iter().map(|a| key_value(r, a).to_string()).collect();
        let k = if key_value(r, axis) == values[0] { 0 } else { 1 };
        by_key.entry(key.join(",")).or_default()[k] = Some(q(r));
    }
    let pairs: Vec<(f64, f64)> = by_key.values().map(|p| (p[0].expect("low run"), p[1].expect("high run"))).collect();
    let n = pairs.len() as f64;
    let d: Vec<f64> = pairs.iter().map(|p| p.1 - p.0).collect();
    let mean = d.iter().sum::<f64>() / n;
    let sd = (d.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    let lo = pairs.iter().map(|p| p.0).sum::<f64>() / n;
    let hi = pairs.iter().map(|p| p.1).sum::<f64>() / n;
    (mean, sd / n.sqrt(), lo, hi, pairs.len())
}

/// sigma_c (Pa) of a row.
fn sigma_c(r: &ResultsRow) -> f64 {
    r.sigma_c_pa
}

/// E (Pa) of a row; every run of this study has one.
fn youngs_modulus(r: &ResultsRow) -> f64 {
    r.youngs_modulus_pa.unwrap_or_else(|| panic!("{}: no E", r.run_id))
}

/// The claims section of a report.md: from its heading to the next `## ` heading.
fn claim_section(report: &str) -> &str {
    let start = report.find("## The paper's claims beside ours").expect("report.md has the claim table");
    let rest = &report[start..];
    let end = rest[3..].find("\n## ").map_or(rest.len(), |i| i + 3);
    rest[..end].trim_end()
}

#[test]
fn small_study_reproduces_the_papers_directions() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("ci");
    let t0 = std::time::Instant::now();
    let o = Command::new(env!("CARGO_BIN_EXE_bdem"))
        .args(["study", "run", "paper", "--particles", "300", "--realizations", "2"])
        .args(["--subset", "d_crit=0.01,0.07", "--subset", "k_t=0.1,1", "--subset", "mu=0,0.3"])
        .args(["--threads", "2", "--quiet", "--out", out.to_str().unwrap()])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    eprintln!("CI study: 16 runs in {:.1} s", t0.elapsed().as_secs_f64());

    let t = ResultsTable::read(&out.join("results.csv")).unwrap();
    assert_eq!(t.rows.len(), 16, "one row per run");
    for r in &t.rows {
        assert_eq!(r.n_particles, 300);
        assert!(r.youngs_modulus_pa.is_some(), "every run has an E: {}", r.run_id);
        assert_eq!(r.backend, "cpu");
    }

    for axis in ["d_crit", "k_t"] {
        let (m, se, lo, hi, n) = paired(&t, axis, sigma_c);
        assert_eq!(n, 8);
        eprintln!(
            "sigma_c vs {axis}: mean {:.1} -> {:.1} MPa, paired difference {:.1} +- {:.1} MPa",
            lo / 1e6,
            hi / 1e6,
            m / 1e6,
            se / 1e6
        );
        assert!(m > 2.0 * se, "sigma_c does not increase with {axis} beyond 2 SE: {m:.4e} vs SE {se:.4e}");
        assert!(hi >= 1.2 * lo, "sigma_c rises less than 20 % with {axis}: {lo:.4e} -> {hi:.4e} Pa");

        let (m, se, lo, hi, _) = paired(&t, axis, youngs_modulus);
        eprintln!(
            "E vs {axis}: mean {:.2} -> {:.2} GPa, paired difference {:.2} +- {:.2} GPa",
            lo / 1e9,
            hi / 1e9,
            m / 1e9,
            se / 1e9
        );
        assert!(m >= -2.0 * se, "E decreases with {axis} beyond 2 SE: {m:.4e} vs SE {se:.4e}");
        assert!(hi >= 0.9 * lo, "E falls by more than 10 % with {axis}: {lo:.4e} -> {hi:.4e} Pa");
    }

    let (m, se, lo, hi, n) = paired(&t, "mu", youngs_modulus);
    assert_eq!(n, 8);
    eprintln!(
        "E vs mu: mean {:.2} -> {:.2} GPa, paired difference {:.2} +- {:.2} GPa",
        lo / 1e9,
        hi / 1e9,
        m / 1e9,
        se / 1e9
    );
    assert!(m >= -2.0 * se, "E decreases with mu beyond 2 SE: {m:.4e} vs SE {se:.4e}");
    assert!(hi >= 0.9 * lo, "E falls by more than 10 % with mu: {lo:.4e} -> {hi:.4e} Pa");
    let stops: Vec<&str> = t.rows.iter().map(|r| r.stop.as_str()).collect();
    eprintln!(
        "stops: {} eps_max, {} validity_limit",
        stops.iter().filter(|s| **s == "eps_max").count(),
        stops.iter().filter(|s| **s == "validity_limit").count()
    );
    assert!(stops.iter().all(|s| *s == "eps_max" || *s == "validity_limit"), "no early stop in the study: {stops:?}");

    // The regression in the report agrees: the sigma_c slopes' 95 % intervals lie above 0.
    let reg: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("regression.json")).unwrap()).unwrap();
    for term in ["d_crit", "k_t"] {
        let c = reg["sigma_c"]["coefficients"].as_array().unwrap().iter().find(|c| c["term"] == term).unwrap();
        assert!(c["ci95"][0].as_f64().unwrap() > 0.0, "sigma_c slope of {term}: {c}");
    }
    // ... and so does the best-fitting model of the panel (lowest leave-one-out error):
    // its d_crit and k_t terms (the axis itself or its logarithm) have 95 % intervals above 0.
    let best = reg["panel"]["best"].as_array().unwrap().iter().find(|b| b["quantity"] == "sigma_c").unwrap();
    let fit = &reg["panel"]["fits"][best["fit"].as_u64().unwrap() as usize];
    eprintln!("best sigma_c model: {} (LOO-CV MAPE {})", best["model"], best["loo_mape"]);
    for axis in ["d_crit", "k_t"] {
        let forms = [axis.to_string(), format!("ln({axis})")];
        let c = fit["fit"]["coefficients"]
            .as_array()
            .unwrap()
            .iter()
            .find(|c| forms.iter().any(|f| c["term"] == f.as_str()))
            .unwrap_or_else(|| panic!("best model {} has no {axis} or ln({axis}) term: {fit}", best["model"]));
        assert!(c["ci95"][0].as_f64().unwrap() > 0.0, "best model's {axis} term: {c}");
    }
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    for want in
        ["| sigma_c grows linearly with d_crit |", "| the sigma_c regression's error | 4.83 % |", "16 of 16 complete"]
    {
        assert!(report.contains(want), "report.md lacks `{want}`");
    }
    insta::assert_snapshot!("claim_table", claim_section(&report));
    // Every figure, PNG and SVG (the Fig. 2 run is d_crit = 0.07, k_t = 1, mu = 0, the
    // nearest to the paper's in this subset).
    let figs = [
        "fig2_eps_0.000",
        "fig2_eps_0.040",
        "fig2_eps_0.070",
        "fig2_eps_0.100",
        "fig3a",
        "fig3b",
        "fig4a",
        "fig4b",
        "fig4c",
        "fig4d",
    ];
    for f in figs {
        let png =
            std::fs::read(out.join("figures").join(format!("{f}.png"))).unwrap_or_else(|e| panic!("{f}.png: {e}"));
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n", "{f}.png");
        let svg = std::fs::read_to_string(out.join("figures").join(format!("{f}.svg"))).unwrap();
        assert!(svg.contains("<svg"), "{f}.svg");
    }
    assert!(report.contains("nearest in this study: d_crit = 0.07 instead of 0.05, mu = 0 instead of 0.1"), "{report}");
}
