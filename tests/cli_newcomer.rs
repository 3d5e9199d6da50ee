//! What a new user trips on (issue 46): the command line refuses early and in words what
//! would otherwise run silently or fail late.

use std::process::Command;

fn bdem_in(dir: &std::path::Path, args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_bdem")).current_dir(dir).args(args).output().expect("bdem runs")
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// `--preset` with `--deck` is refused by clap (exit 2) naming both, before any work:
/// the deck would otherwise win silently.
#[test]
fn preset_and_deck_together_are_refused() {
    let d = tempfile::tempdir().unwrap();
    std::fs::write(d.path().join("x.toml"), "version = 1\n").unwrap();
    let o = bdem_in(d.path(), &["run", "--preset", "small", "--deck", "x.toml", "--out", "o"]);
    assert_eq!(o.status.code(), Some(2));
    let e = text(&o.stderr);
    assert!(e.contains("--deck") && e.contains("--preset") && e.contains("cannot be used with"), "{e}");
    assert!(!d.path().join("o").exists(), "nothing may run");
    // Either alone is still accepted (checked without running: `bdem check` shares the deck).
    let o = bdem_in(d.path(), &["check", "preset:small"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
}

/// `--out FILE` (a regular file, or a path under one) is refused at once with exit 2,
/// naming `--out`, the path and what is allowed, by `bdem run`, `bdem study run` and
/// `bdem calibrate`: `bdem run` used to compute the whole run and then fail with "File
/// exists". Each refusal must come in well under the run's time (a second here).
#[test]
fn out_that_is_a_file_is_refused_before_anything_runs() {
    let d = tempfile::tempdir().unwrap();
    std::fs::write(d.path().join("f"), "mine\n").unwrap();
    let cases: [&[&str]; 4] = [
        &["run", "--preset", "small", "--out", "f"],
        &["run", "--preset", "small", "--out", "f/sub"],
        &["study", "run", "paper", "--particles", "100", "--realizations", "1", "--out", "f"],
        &["calibrate", "example", "--out", "f"],
    ];
    for args in cases {
        let t0 = std::time::Instant::now();
        let o = bdem_in(d.path(), args);
        let e = text(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {e}");
        let out = args.last().unwrap();
        assert!(
            e.contains(&format!("--out {out} ")) && e.contains("allowed a folder, or a path that does not exist"),
            "{args:?}: {e}"
        );
        assert!(t0.elapsed().as_secs_f64() < 1.0, "{args:?} took {:?}", t0.elapsed());
    }
    assert_eq!(std::fs::read_to_string(d.path().join("f")).unwrap(), "mine\n", "the file is left alone");
}

/// From a folder outside the repository, `bdem validate PEER` finds its cases under the
/// repository the binary was built in (`ROOT/target/release/bdem`), and a cases folder
/// that does not exist is refused with a way that works: the `--cases-dir` option the
/// peer subcommands have (there is no `--cases`).
#[test]
fn validate_runs_from_another_folder_and_names_the_option_that_exists() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let d = tempfile::tempdir().unwrap();
    let refs = root.join("reference_inputs/liggghts");
    let o = bdem_in(
        d.path(),
        &["validate", "liggghts", "head_on", "--references", refs.to_str().unwrap(), "--report", "rep"],
    );
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    assert!(d.path().join("rep/VERIFICATION.md").is_file());
    let o = bdem_in(d.path(), &["validate", "yade", "--cases-dir", "nowhere"]);
    assert_eq!(o.status.code(), Some(2));
    let e = text(&o.stderr);
    assert!(e.contains("nowhere: ") && e.contains("bdem validate liggghts|yade --cases-dir DIR"), "{e}");
    assert!(!e.contains("--cases DIR"), "{e}");
}

/// `bdem run` defaults to `--backend auto`, as `bdem study run`, `bdem calibrate` and
/// Python's `bdem.run` do: where no CUDA device is usable it runs on the CPU without a
/// note (stderr as with `--backend cpu`), and the run folder is byte for byte that of
/// `--backend cpu`, `summary.json`'s `backend` included. On a machine with a GPU the
/// default runs on it (the parity tests compare that), and only the quiet default is
/// checked here.
#[test]
fn run_defaults_to_auto_and_falls_back_to_the_cpu_quietly() {
    let d = tempfile::tempdir().unwrap();
    let o = bdem_in(d.path(), &["run", "--preset", "small", "--out", "auto", "--json"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let e = text(&o.stderr);
    assert!(!e.contains("--backend auto"), "the default falls back without a note: {e}");
    let summary: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    if summary["backend"] != "cpu" {
        return;
    }
    let o = bdem_in(d.path(), &["run", "--preset", "small", "--out", "cpu", "--json", "--backend", "cpu"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    for f in ["stress_strain.csv", "breaks.csv", "summary.json"] {
        let a = std::fs::read(d.path().join("auto").join(f)).unwrap();
        let b = std::fs::read(d.path().join("cpu").join(f)).unwrap();
        assert!(a == b, "{f} differs between the default and --backend cpu");
    }
}
