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
