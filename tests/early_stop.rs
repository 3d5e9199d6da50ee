//! The early stop after the peak (loading.stop_below_peak_fraction) must not fire before
//! the top row has touched the sample. Reproduction from the study's protocol checks: in
//! this unconfined sample the top row starts 1.4 um above the highest particle, the
//! stress at eps = 0 is the residual stress of bonding (5.3e4 Pa), and it decays while the
//! wall approaches; when that start value counted as the peak, the decay below 0.6 x it
//! ended the run at eps = 0.0024 with sigma_c = 0.053 MPa and the wall never touching.
//! Expected now: the run reaches eps_max (0.01 here, before any peak of this strong
//! sample), with the wall pushing (sigma_yy_wall > 0) long before.

use bdem::deck::presets::preset;
use bdem::deck::Deck;
use bdem::protocol::{run, Quiet, RunOptions};

/// The whole run of an embedded preset with `--set` overrides.
fn run_preset(name: &str, overrides: &[&str]) -> bdem::protocol::RunResult {
    let o: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    let d = Deck::from_toml_with_overrides(preset(name).unwrap(), &o).unwrap();
    run(&d, &RunOptions::default(), &mut Quiet).unwrap()
}

#[test]
fn early_stop_waits_for_the_top_row_to_touch() {
    let r = run_preset(
        "small",
        &[
            "sample.seed=1",
            "loading.confinement=unconfined",
            "contact.d_crit_over_r_max=0.07",
            "contact.k_t_over_k_r=1",
            "contact.mu=0.1",
            "loading.wall_speed_m_per_s=0.1",
            "loading.eps_max=0.01",
        ],
    );
    let first_touch = r.records.iter().find(|x| x.sigma_yy_wall_pa > 0.0).map(|x| x.eps_yy);
    let last = r.records.last().unwrap().eps_yy;
    println!(
        "first wall contact at eps {first_touch:?}, run ended at eps {last:.5}, sigma_c {:.4e} Pa",
        r.summary.sigma_c_pa
    );
    assert!(first_touch.is_some_and(|e| e < 0.005), "the top row pushes on the sample early in the run");
    assert!(last >= 0.01, "the run reaches eps_max instead of stopping at eps {last}");
    assert!(r.summary.sigma_c_pa > 1e7, "a loaded sample, not the residual stress");
}

/// Nor may it fire while the top row knocks a sample that is not yet seated on the bottom
/// one. Reproduction from the paper-size calibration of 2026-12-24 (docs/calibrate/README.md,
/// "The paper's size"): at 4000 particles, seed 2, d_crit 0.0513 R_max, k_t 0.344 k_r,
/// mu 0.1, the top platen's stress rises to 9 MPa by eps = 0.12 % with the bottom one
/// carrying almost nothing, then the sample leaves the top platen and the stress decays;
/// with that transient as the peak, the stop at 80 % ended the test at eps = 0.37 % with
/// sigma_c = 5.4 MPa and one bond broken. Expected now: the transient does not count
/// (the platens' loads differ by more than half the top's), the test goes on to real
/// loading, seated from eps of about 0.6 %, and reaches eps_max = 0.8 % on the rising
/// branch.
#[test]
fn early_stop_waits_for_the_bottom_to_carry_the_load() {
    let r = run_preset(
        "paper",
        &[
            "sample.seed=2",
            "contact.d_crit_over_r_max=0.0513",
            "contact.k_t_over_k_r=0.344",
            "contact.mu=0.1",
            "loading.stop_below_peak_fraction=0.8",
            "loading.eps_max=0.008",
        ],
    );
    let unseated = r
        .records
        .iter()
        .filter(|x| x.eps_yy < 0.003 && x.sigma_yy_wall_pa > 1e6)
        .any(|x| !bdem::physics::measure::seated(x.sigma_yy_wall_pa, x.sigma_yy_bottom_wall_pa));
    let last = r.records.last().unwrap().eps_yy;
    println!("unseated transient: {unseated}, run ended at eps {last:.5}, sigma_c {:.4e} Pa", r.summary.sigma_c_pa);
    assert!(unseated, "the reproduction has its unseated transient (else it proves nothing)");
    assert!(last >= 0.008, "the run reaches eps_max instead of stopping at eps {last}");
    assert!(r.summary.sigma_c_pa > 2e7, "sigma_c of the loaded sample, not of the transient");
}

/// Why a run ended is said every time (issue 46): summary.json's `stop` and the screen's
/// last line. The unconfined small sample softens after its peak and the peak rule ends
/// it before eps_max; with the rule off it runs to eps_max.
#[test]
fn the_stop_reason_is_always_said() {
    let soft = run_preset("small", &["loading.confinement=unconfined"]);
    let s = &soft.summary;
    assert_eq!(s.stop, "softened", "final eps {}", s.final_eps_yy);
    assert!(s.final_eps_yy < s.deck.loading.eps_max);
    assert!(s.stopped_by.is_none());
    let line = s.describe().pop().unwrap();
    assert!(
        line.starts_with("stopped by the peak rule at eps_yy =") && line.contains("below 0.6 of its peak"),
        "{line}"
    );
    let full = run_preset("small", &["loading.stop_below_peak_fraction=0", "loading.eps_max=0.005"]);
    assert_eq!(full.summary.stop, "eps_max");
    assert!(full.summary.describe().pop().unwrap().contains("(loading.eps_max = 0.005)"));
    let json = serde_json::to_value(&full.summary).unwrap();
    assert_eq!(json["stop"], "eps_max");
}
