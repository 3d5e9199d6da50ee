//! The report folder of a validation run:
//!
//! ```text
//! DIR/report.txt              the table (case, quantity, bdem, peer, error, tolerance, pass) and notes
//! DIR/results.csv             the same table, machine-readable
//! DIR/<case>/in.liggghts      the generated deck, data file, and LIGGGHTS' dump and log
//! DIR/<case>/data.liggghts
//! DIR/<case>/dump.liggghts
//! DIR/<case>/log.liggghts
//! DIR/<case>/bdem.csv         bdem's frames; DIR/<case>/liggghts.csv the peer's, same columns
//! DIR/<case>/checks.txt       this case's lines of the table
//! DIR/<case>/*.png            one plot per pair of curves (bdem and the peer)
//! ```

use super::compare::{Check, PlotData};
use super::{CaseResult, Trajectory, ValidateError};
use crate::output::plot::{render, Figure, Series};
use crate::output::write_atomic;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Header of the per-code frame CSV files.
pub const FRAMES_HEADER: &str = "step,particle,x_m,y_m,vx_m_per_s,vy_m_per_s,fx_n,fy_n";

/// Frames as CSV (shortest round-trip numbers), one row per particle and output step.
pub fn frames_csv(t: &Trajectory) -> String {
    let mut s = String::from(FRAMES_HEADER);
    s.push('\n');
    for f in &t.frames {
        for p in 0..f.pos.len() {
            let _ = writeln!(
                s,
                "{},{p},{:e},{:e},{:e},{:e},{:e},{:e}",
                f.step, f.pos[p].x, f.pos[p].y, f.vel[p].x, f.vel[p].y, f.force[p].x, f.force[p].y
            );
        }
    }
    s
}

/// The table of checks with its header (`peer` names the peer column).
pub fn table(checks: &[Check], peer: &str) -> String {
    let mut s = Check::header(peer);
    s.push('\n');
    for c in checks {
        s.push_str(&c.line());
        s.push('\n');
    }
    s
}

fn csv_field(s: &str) -> String {
    if s.contains([',', '"']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// The table as CSV: case, quantity, bdem, peer, error, criterion, limit, pass.
pub fn results_csv(checks: &[Check]) -> String {
    use super::compare::Criterion;
    let mut s = String::from("case,quantity,bdem,peer,error,criterion,limit,pass\n");
    for c in checks {
        let (kind, limit) = match c.criterion {
            Criterion::Relative { tolerance } => ("relative", tolerance),
            Criterion::AtMost { bound } => ("at_most", bound),
            Criterion::AtLeast { threshold } => ("at_least", threshold),
            Criterion::Info => ("info", f64::NAN),
        };
        let _ = writeln!(
            s,
            "{},{},{:e},{:e},{:e},{kind},{limit:e},{}",
            csv_field(&c.case),
            csv_field(&c.quantity),
            c.bdem,
            c.peer,
            c.error,
            c.pass
        );
    }
    s
}

/// Renders one plot (PNG, 1000 x 640 px).
pub fn render_plot(p: &PlotData, path: &Path) -> Result<(), ValidateError> {
    let series: Vec<Series> = p
        .curves
        .iter()
        .map(|c| Series { label: c.label.clone(), x: &c.x, y: &c.y, width: c.width, color: c.color })
        .collect();
    let fig = Figure {
        title: p.title.clone(),
        x_label: p.x_label.clone(),
        y_label: p.y_label.clone(),
        series,
        ..Default::default()
    };
    render(&fig, path, 1000, 640)
        .map_err(|e| ValidateError::Io { path: path.display().to_string(), message: e.to_string() })
}

fn write(path: &Path, bytes: &[u8]) -> Result<(), ValidateError> {
    write_atomic(path, bytes)
        .map_err(|e| ValidateError::Io { path: path.display().to_string(), message: e.to_string() })
}

/// [`write_case`] for a case compared against stored references: copies the reference
/// files `files` that exist in `stored` into `dir` first, so the report folder holds the
/// peer's inputs and outputs as a live run's does. Returns `dir`.
pub fn write_stored_case(
    dir: PathBuf,
    stored: &Path,
    files: &[&str],
    r: &CaseResult,
    peer: &str,
) -> Result<PathBuf, ValidateError> {
    let io = |p: &Path, e: std::io::Error| ValidateError::Io { path: p.display().to_string(), message: e.to_string() };
    std::fs::create_dir_all(&dir).map_err(|e| io(&dir, e))?;
    for f in files {
        if stored.join(f).is_file() {
            std::fs::copy(stored.join(f), dir.join(f)).map_err(|e| io(&dir.join(f), e))?;
        }
    }
    write_case(&dir, r, peer)?;
    Ok(dir)
}

/// Writes a case's files into `dir` (the deck, data, dump and log are already there,
/// written by the run): both codes' frames, its checks and its plots.
pub fn write_case(dir: &Path, r: &CaseResult, peer: &str) -> Result<(), ValidateError> {
    std::fs::create_dir_all(dir)
        .map_err(|e| ValidateError::Io { path: dir.display().to_string(), message: e.to_string() })?;
    write(&dir.join("bdem.csv"), frames_csv(&r.bdem.trajectory).as_bytes())?;
    write(&dir.join(format!("{}.csv", peer.to_lowercase())), frames_csv(&r.peer).as_bytes())?;
    let mut text = table(&r.comparison.checks, peer);
    for n in &r.comparison.notes {
        let _ = writeln!(text, "note: {n}");
    }
    write(&dir.join("checks.txt"), text.as_bytes())?;
    for p in &r.comparison.plots {
        render_plot(p, &dir.join(&p.file))?;
    }
    Ok(())
}

/// Writes `report.txt` and `results.csv` of all cases into `dir` and returns the text of
/// `report.txt`: `header` (peer version, date), the table, the notes, and a last line with
/// the counts, the failed cases, the run times and the folder.
pub fn write_summary(dir: &Path, results: &[CaseResult], peer: &str, header: &str) -> Result<String, ValidateError> {
    std::fs::create_dir_all(dir)
        .map_err(|e| ValidateError::Io { path: dir.display().to_string(), message: e.to_string() })?;
    let checks: Vec<Check> = results.iter().flat_map(|r| r.comparison.checks.iter().cloned()).collect();
    let mut text = String::from(header);
    text.push_str(&table(&checks, peer));
    for r in results {
        for n in &r.comparison.notes {
            let _ = writeln!(text, "note ({}): {n}", r.case.name);
        }
    }
    let failed: Vec<&str> = results.iter().filter(|r| !r.passed()).map(|r| r.case.name.as_str()).collect();
    let bdem_s: f64 = results.iter().map(|r| r.bdem_seconds).sum();
    let peer_times: Vec<f64> = results.iter().filter_map(|r| r.peer_seconds).collect();
    let peer_s = if peer_times.is_empty() {
        format!("{peer} not run (stored outputs)")
    } else {
        format!("{peer} {:.2} s", peer_times.iter().sum::<f64>())
    };
    let _ = writeln!(
        text,
        "{} cases, {} checks, {} failed{}; bdem {bdem_s:.2} s, {peer_s}; report in {}",
        results.len(),
        checks.len(),
        checks.iter().filter(|c| !c.pass).count(),
        if failed.is_empty() { String::new() } else { format!(" (cases: {})", failed.join(", ")) },
        dir.display()
    );
    write(&dir.join("report.txt"), text.as_bytes())?;
    write(&dir.join("results.csv"), results_csv(&checks).as_bytes())?;
    Ok(text)
}
