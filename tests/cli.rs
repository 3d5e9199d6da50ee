//! The `bdem` command end to end: exit codes, messages, output files. The whole output of
//! `bdem presets` and of `bdem check` is kept as insta snapshots (`tests/snapshots/cli__*.snap`,
//! README "Snapshots"): a changed table or deck fails until its snapshot is reviewed.

use std::path::Path;
use std::process::Command;

fn bdem(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_bdem")).args(args).output().expect("bdem runs")
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

#[test]
fn presets_are_listed_and_printed() {
    let o = bdem(&["presets"]);
    assert!(o.status.success());
    let s = text(&o.stdout);
    assert!(s.contains("paper") && s.contains("small"), "{s}");
    insta::assert_snapshot!("presets", s);
    let o = bdem(&["presets", "paper"]);
    assert!(text(&o.stdout).contains("n_particles = 4000"));
    insta::assert_snapshot!("presets_paper", text(&o.stdout));
    let o = bdem(&["presets", "nope"]);
    assert!(!o.status.success());
    assert!(text(&o.stderr).contains("unknown preset `nope`"));
}

#[test]
fn check_prints_the_resolved_deck_and_the_bound() {
    let o = bdem(&["check", "preset:small", "--set", "contact.mu=0.3"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let s = text(&o.stdout);
    assert!(s.contains("mu = 0.3"), "{s}");
    assert!(s.contains("tau_max = 0.2 D_min / V_p = 8.1086e-10 s"), "{s}");
    assert!(s.contains("estimated steps"), "{s}");
    insta::assert_snapshot!("check_small_mu_0_3", s);
}

#[test]
fn bad_deck_exits_non_zero_naming_the_key() {
    let deck = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/decks/bad/negative_mu.toml");
    let o = bdem(&["check", deck.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o.stderr).contains("deck key `contact.mu` = -0.1 is out of range"), "{}", text(&o.stderr));
}

#[test]
fn time_step_above_the_bound_is_refused_unless_forced() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("run");
    let o = bdem(&["run", "--preset", "small", "--set", "time.dt_s=1e-8", "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let e = text(&o.stderr);
    assert!(e.contains("above the stability bound 8.1086e-10 s") && e.contains("--allow-unstable-dt"), "{e}");
    assert!(!out.exists(), "nothing may be written for a refused deck");
    let o = bdem(&[
        "run",
        "--preset",
        "small",
        "--quiet",
        "--allow-unstable-dt",
        "--set",
        "time.dt_s=9e-10",
        "--set",
        "loading.eps_max=0.002",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o.stderr));
}

#[test]
fn run_writes_every_output_and_no_temp_file() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("run");
    let o = bdem(&[
        "run",
        "--preset",
        "small",
        "--quiet",
        "--threads",
        "2",
        "--seed",
        "3",
        "--set",
        "loading.eps_max=0.004",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    assert!(text(&o.stdout).starts_with("bdem run: sigma_c = "));
    for f in ["stress_strain.csv", "breaks.csv", "summary.json", "stress_strain.png", "deck.toml"] {
        assert!(out.join(f).metadata().unwrap().len() > 0, "{f}");
    }
    for e in std::fs::read_dir(&out).unwrap() {
        let n = e.unwrap().file_name().to_string_lossy().into_owned();
        assert!(!n.starts_with('.'), "temporary file left: {n}");
    }
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["seed"], 3);
    assert_eq!(s["n_particles"], 300);
    for k in [
        "sigma_c_pa",
        "eps_at_peak",
        "dt_s",
        "wall_speed_m_per_s",
        "thickness_m",
        "n_bonds_formed",
        "deck_hash",
        "bdem_version",
    ] {
        assert!(!s[k].is_null(), "summary.json lacks {k}");
    }
    assert!(s["dt_bound"]["tau_max_s"].as_f64().unwrap().to_string().len() > 3);
    let csv = std::fs::read_to_string(out.join("stress_strain.csv")).unwrap();
    assert!(csv.starts_with(
        "eps_yy,sigma_yy_contacts_pa,sigma_yy_wall_pa,sigma_xx_contacts_pa,sigma_xy_contacts_pa,bonds_intact"
    ));
    assert!(bdem::output::csv::read_stress_strain(&out).unwrap().len() >= 10);
    // The written deck runs again as is.
    let o = bdem(&["check", out.join("deck.toml").to_str().unwrap()]);
    assert!(o.status.success());
}

#[test]
fn zero_threads_is_refused() {
    let o = bdem(&["run", "--preset", "small", "--threads", "0", "--out", "/nonexistent/x"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o.stderr).contains("--threads 0 is out of range"));
}

/// Numeric options that are not numbers are refused in words ("an integer", "a number"),
/// naming the option and the value, with a non-zero exit and nothing run.
#[test]
fn numeric_options_are_refused_in_words() {
    for (args, words) in [
        (&["run", "--preset", "small", "--threads", "abc"][..], "\"abc\" is not an integer"),
        (&["run", "--preset", "small", "--checkpoint-every", "1.5"][..], "\"1.5\" is not an integer"),
        (&["bench", "--threads", "1,x"][..], "\"x\" is not an integer"),
        (&["study", "show", "--realizations", "two"][..], "\"two\" is not an integer"),
        (&["render", "out/none", "--strain", "x"][..], "\"x\" is not a number"),
    ] {
        let o = bdem(args);
        let e = text(&o.stderr);
        assert!(!o.status.success(), "{args:?} must fail");
        assert!(e.contains(words) && e.contains("--"), "{args:?}: {e}");
        assert!(!e.contains("invalid digit") && !e.contains("usize") && !e.contains("f64"), "{args:?}: {e}");
    }
}

#[test]
fn json_prints_the_summary() {
    let d = tempfile::tempdir().unwrap();
    let o = bdem(&[
        "run",
        "--preset",
        "small",
        "--quiet",
        "--json",
        "--set",
        "loading.eps_max=0.003",
        "--out",
        d.path().to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let v: serde_json::Value = serde_json::from_str(text(&o.stdout).trim()).expect("stdout is one JSON document");
    assert_eq!(v["n_particles"], 300);
    assert!(v["sigma_c_pa"].as_f64().unwrap() > 0.0);
}

/// `--backend cuda` where no CUDA device is usable is an error naming the reason (never a
/// panic, nothing written); `--backend auto` then says it uses the CPU and runs. On a
/// machine with a usable device the first half does not apply and only `auto` is checked
/// to run.
#[test]
fn backend_cuda_without_a_device_is_a_clear_error_and_auto_falls_back() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("run");
    let out_s = out.to_str().unwrap();
    let short = ["--preset", "small", "--set", "loading.eps_max=0.002", "--quiet", "--out", out_s];
    let no_device =
        bdem::backend::select(bdem::backend::Requested::Backend(bdem::backend::BackendChoice::Cuda), None).is_err();
    if no_device {
        let mut a = vec!["run", "--backend", "cuda"];
        a.extend(short);
        let o = bdem(&a);
        assert_eq!(o.status.code(), Some(2), "exit code 2: an option that cannot be honoured here");
        let e = text(&o.stderr);
        assert!(e.contains("--backend cuda: no usable CUDA device"), "{e}");
        assert!(!e.contains("panicked"), "{e}");
        assert!(!out.join("summary.json").exists());
    }
    let mut a = vec!["run", "--backend", "auto"];
    a.extend(short);
    let o = bdem(&a);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let b = s["backend"].as_str().unwrap();
    if no_device {
        assert_eq!(b, "cpu");
    } else {
        assert!(b.starts_with("cuda"), "{b}");
    }
}

/// `bdem study run --gpus`: with `--backend cpu` a clear error (exit 2, no study folder);
/// a device the host lacks is refused naming the value and the range (here, without a
/// CUDA driver, the driver's absence is named instead); nothing is run or written.
#[test]
fn study_gpus_option_is_checked_before_anything_runs() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("study");
    let out_s = out.to_str().unwrap();
    let base = ["study", "run", "paper", "--particles", "300", "--realizations", "1", "--quiet", "--out", out_s];
    let mut a = base.to_vec();
    a.extend(["--backend", "cpu", "--gpus", "all"]);
    let o = bdem(&a);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o.stderr));
    assert!(text(&o.stderr).contains("--gpus all needs the CUDA backend"), "{}", text(&o.stderr));
    assert!(!out.exists());

    let mut a = base.to_vec();
    a.extend(["--gpus", "0,99"]);
    let o = bdem(&a);
    let e = text(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{e}");
    match bdem::backend::cuda::device_count() {
        Ok(n) => assert!(e.contains("device 99 does not exist") && e.contains(&format!("{n} CUDA device")), "{e}"),
        Err(_) => assert!(e.contains("--gpus 0,99: no usable CUDA driver"), "{e}"),
    }
    assert!(!e.contains("panicked"), "{e}");
    assert!(!out.join("results.csv").exists());
}

/// A reader that stops reading (`bdem presets | head -0`) ends bdem quietly, as any Unix
/// filter: killed by SIGPIPE (or done, if it wrote all before the pipe closed), never a
/// panic of `println!` on stderr.
#[cfg(unix)]
#[test]
fn a_closed_stdout_ends_bdem_without_a_panic() {
    use std::os::unix::process::ExitStatusExt;
    use std::process::Stdio;
    let mut child = Command::new(env!("CARGO_BIN_EXE_bdem"))
        .args(["study", "show", "paper"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("bdem runs");
    drop(child.stdout.take()); // the reader is gone before bdem writes
    let out = child.wait_with_output().expect("bdem ends");
    let err = text(&out.stderr);
    assert!(!err.contains("panicked"), "{err}");
    assert!(out.status.success() || out.status.signal() == Some(13), "{:?}: {err}", out.status);
}

/// `bdem run --preset diametral` end to end: the results summary.json and the screen
/// promise, the force-displacement curve, the disc figure and its VTK frame; and the place
/// of the first breaks. The first ten bonds to break in loading lie near the loaded
/// diameter: their median distance from it is within the band the summary states,
/// R/2 (`FIRST_BREAK_BAND_OVER_RADIUS`, where the elastic disc's tension has fallen to
/// 0.36 of its centre value). Measured: a median of 0.071 R (seed 1); they are shear
/// breaks under the platens (0.8-0.96 R from the centre), not a split starting at the
/// centre: the model's disc has no tension across the loaded diameter (docs/model.md §9).
#[test]
fn diametral_preset_writes_its_results_and_breaks_near_the_loaded_diameter() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("disc");
    let o = bdem(&["run", "--preset", "diametral", "--quiet", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let screen = text(&o.stdout);
    assert!(screen.contains("diametral: F_peak =") && screen.contains("sigma_t = 2F/(pi D t)"), "{screen}");
    for f in [
        "summary.json",
        "stress_strain.csv",
        "breaks.csv",
        "force_displacement.csv",
        "force_displacement.png",
        "disc_broken_bonds.png",
        "disc_final.vtu",
    ] {
        assert!(out.join(f).is_file(), "{f} written");
    }
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["test"], "diametral");
    let r = &s["diametral"];
    let (f, dm, t) =
        (r["peak_force_n"].as_f64().unwrap(), r["diameter_m"].as_f64().unwrap(), r["thickness_m"].as_f64().unwrap());
    assert!(f > 0.0 && (dm - 1e-3).abs() < 1e-15);
    assert!(
        (r["tensile_strength_pa"].as_f64().unwrap() - 2.0 * f / (std::f64::consts::PI * dm * t)).abs()
            <= 1e-9 * f / (dm * t)
    );
    assert!((r["line_load_n_per_mm"].as_f64().unwrap() - f / (t * 1e3)).abs() <= 1e-12 * f / t);
    assert!(r["displacement_at_peak_m"].as_f64().unwrap() > 0.0);
    assert_eq!(r["peak_at_end_of_curve"], false, "the force falls after its peak and the stop rule ends the test");
    let n_in_disc = r["n_particles_in_disc"].as_u64().unwrap();
    assert!((1000..1500).contains(&n_in_disc), "about 1300 particles in the disc: {n_in_disc}");
    let first = r["first_breaks"].as_array().unwrap();
    assert_eq!(first.len(), 10);
    let median = r["first_breaks_median_distance_over_radius"].as_f64().unwrap();
    let band = r["first_break_band_over_radius"].as_f64().unwrap();
    assert_eq!(band, 0.5);
    assert!(median <= band, "the first breaks lie near the loaded diameter: median {median} R, band {band} R");
    let broken = &r["broken_in_loading"];
    assert!(broken["tension"].as_u64().unwrap() + broken["shear"].as_u64().unwrap() >= 10);
    let csv = std::fs::read_to_string(out.join("force_displacement.csv")).unwrap();
    assert!(
        csv.starts_with("displacement_m,force_top_n,force_bottom_n,line_load_n_per_mm,tensile_stress_pa,"),
        "{csv:.200}"
    );
    let vtu = std::fs::read_to_string(out.join("disc_final.vtu")).unwrap();
    assert!(vtu.contains("Name=\"kind\""));
}

/// The diametral test's bad input, refused before anything runs (exit 2, nothing
/// written), each message naming the key, the value and what is allowed.
#[test]
fn diametral_bad_input_is_refused_naming_the_key() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("run");
    let cases: [(&[&str], &str); 4] = [
        (&["--preset", "diametral", "--set", "loading.diameter_m=2e-3"], "`loading.diameter_m` = 0.002 is out of range: allowed a disc diameter from 1.5000e-4 m (10 R_max) to 1.0000e-3 m"),
        (&["--preset", "diametral", "--set", "loading.wall_speed_m_per_s=500"], "`loading.wall_speed_m_per_s` = 500 is out of range: allowed at most 2.4665e2 m/s"),
        (&["--preset", "diametral", "--set", "loading.test=brazil"], "`loading.test`: unknown value `brazil`, expected `uniaxial` or `diametral`"),
        (&["--preset", "small", "--set", "loading.diameter_m=1e-4"], "`loading.diameter_m` = 0.0001 is out of range: allowed no value with loading.test = \"uniaxial\""),
    ];
    for (args, message) in cases {
        let mut a = vec!["run"];
        a.extend_from_slice(args);
        a.extend_from_slice(&["--out", out.to_str().unwrap()]);
        let o = bdem(&a);
        assert_eq!(o.status.code(), Some(2), "{args:?}");
        assert!(text(&o.stderr).contains(message), "{args:?}: {}", text(&o.stderr));
        assert!(!out.exists(), "nothing written for {args:?}");
    }
}
