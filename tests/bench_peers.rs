//! `bdem bench --peer-inputs DIR` (what `scripts/bench-vs-peers.sh` runs): the LIGGGHTS
//! deck and data file and the YADE script carry bdem's sample exactly (every particle,
//! every bond, bdem's masses and time step), and, where the peers are installed, they run
//! and report their timing lines.

#[path = "common/skip.rs"]
mod skip;

use std::path::Path;
use std::process::Command;

fn bench_with_peer_inputs(dir: &Path) -> String {
    let o = Command::new(env!("CARGO_BIN_EXE_bdem"))
        .args(["bench", "--preset", "small", "--steps", "10", "--threads", "1", "--json", "--peer-inputs"])
        .arg(dir)
        .args(["--liggghts-steps", "50", "--yade-steps", "20"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// The counts in the peer inputs equal bdem's: atoms = particles with walls, bonds =
/// bdem's intact bonds (data file and script), one `set atom ID mass` per atom.
#[test]
fn peer_inputs_carry_the_bench_sample() {
    let d = tempfile::tempdir().unwrap();
    let json: serde_json::Value = serde_json::from_str(&bench_with_peer_inputs(d.path())).unwrap();
    let row = &json["rows"][0];
    let (atoms, bonds) = (row["particles_with_walls"].as_u64().unwrap(), row["bonds_intact"].as_u64().unwrap());
    let data = std::fs::read_to_string(d.path().join("liggghts/bench.data")).unwrap();
    assert!(
        data.contains(&format!("\n{atoms} atoms\n")) && data.contains(&format!("\n{bonds} bonds\n")),
        "{data:.300}"
    );
    let deck = std::fs::read_to_string(d.path().join("liggghts/in.bench")).unwrap();
    assert_eq!(deck.matches("\nset atom ").count() as u64, atoms);
    assert!(deck.contains("bond_style harmonic") && deck.contains("exclude molecule free"));
    let script = std::fs::read_to_string(d.path().join("yade/script.py")).unwrap();
    let body = script.split("BONDS = [\n").nth(1).unwrap().split("\n]").next().unwrap();
    assert_eq!(body.matches('(').count() as u64, bonds, "every bond in the YADE script");
    let p = script.split("P = [\n").nth(1).unwrap().split("\n]").next().unwrap();
    assert_eq!(p.lines().count() as u64, atoms, "every particle in the YADE script");
    assert!(script.contains("MODE = 'bench'") && script.contains("Law2_ScGeom6D_CohFrictPhys_CohesionMoment"));
}

/// With the peers installed, both inputs run: LIGGGHTS prints its `Loop time` line for
/// the timed run, YADE its `BENCH` line with every bond still intact after 20 steps and
/// every body bdem wrote. Skipped (with a message) where a peer is missing, unless CI
/// is set.
#[test]
fn peer_inputs_run_in_the_peers() {
    let have = |b: &str| {
        Command::new("sh").args(["-c", &format!("command -v {b}")]).output().is_ok_and(|o| o.status.success())
    };
    if !(have("liggghts") && have("yade")) {
        assert!(std::env::var_os("CI").is_none(), "CI is set: liggghts and yade must be installed");
        return skip::skip("liggghts or yade not installed");
    }
    let d = tempfile::tempdir().unwrap();
    let json: serde_json::Value = serde_json::from_str(&bench_with_peer_inputs(d.path())).unwrap();
    let row = &json["rows"][0];
    let (atoms, bonds) = (row["particles_with_walls"].as_u64().unwrap(), row["bonds_intact"].as_u64().unwrap());
    let lig = d.path().join("liggghts");
    let o = Command::new("liggghts")
        .args(["-in", "in.bench", "-log", "log.liggghts", "-echo", "none"])
        .current_dir(&lig)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stdout));
    let log = std::fs::read_to_string(lig.join("log.liggghts")).unwrap();
    assert!(log.contains(&format!("for 50 steps with {atoms} atoms")), "{log}");
    let yd = d.path().join("yade");
    let o = Command::new("yade").args(["-j1", "-n", "-x", "script.py"]).current_dir(&yd).output().unwrap();
    let text = String::from_utf8_lossy(&o.stdout).into_owned() + &String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{text}");
    let line = text.lines().find(|l| l.starts_with("BENCH ")).unwrap_or_else(|| panic!("no BENCH line: {text}"));
    assert!(line.contains(&format!(" bodies {atoms} ")) && line.ends_with(&format!(" intact {bonds}")), "{line}");
}
