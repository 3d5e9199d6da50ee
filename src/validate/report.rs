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
use super::error::ValidateError;
use super::references::utc_now;
use super::result::CaseResult;
use super::trajectory::Trajectory;
use crate::io_error::IoError;
use crate::output::csv::{columns, sci, write_table};
use crate::output::plot::{render, Figure, Series};
use crate::output::write_atomic;
use crate::physics::math::Real;
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// One row of a code's frame table (`bdem.csv`, `liggghts.csv`, `yade.csv`): a particle
/// at an output step.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct FrameRow {
    /// `step`: the output step.
    pub step: u64,
    /// `particle`: the particle (index in the case).
    pub particle: usize,
    /// `x_m`: centre x (m).
    #[serde(serialize_with = "sci")]
    pub x_m: Real,
    /// `y_m`: centre y (m).
    #[serde(serialize_with = "sci")]
    pub y_m: Real,
    /// `vx_m_per_s`: velocity x at the end of the step (m/s).
    #[serde(serialize_with = "sci")]
    pub vx_m_per_s: Real,
    /// `vy_m_per_s`: velocity y (m/s).
    #[serde(serialize_with = "sci")]
    pub vy_m_per_s: Real,
    /// `fx_n`: net contact and bond force x of the step (N).
    #[serde(serialize_with = "sci")]
    pub fx_n: Real,
    /// `fy_n`: net force y (N).
    #[serde(serialize_with = "sci")]
    pub fy_n: Real,
}

/// Frames as CSV ([`FrameRow`]), one row per particle and output step.
pub fn frames_csv(t: &Trajectory) -> String {
    let rows = t.frames.iter().flat_map(|f| {
        (0..f.pos.len()).map(move |p| FrameRow {
            step: f.step,
            particle: p,
            x_m: f.pos[p].x,
            y_m: f.pos[p].y,
            vx_m_per_s: f.vel[p].x,
            vy_m_per_s: f.vel[p].y,
            fx_n: f.force[p].x,
            fy_n: f.force[p].y,
        })
    });
    write_table(columns::<FrameRow>(), rows)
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

/// One row of a validation's `results.csv`: a check.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CheckRow {
    /// `case`: the case's name.
    pub case: String,
    /// `quantity`: what was compared (quoted when it holds a comma).
    pub quantity: String,
    /// `bdem`: bdem's value (the quantity's unit).
    #[serde(serialize_with = "sci")]
    pub bdem: Real,
    /// `peer`: the peer's value (the quantity's unit).
    #[serde(serialize_with = "sci")]
    pub peer: Real,
    /// `error`: the relative error (-), or for bound checks the worse of the two values.
    #[serde(serialize_with = "sci")]
    pub error: Real,
    /// `criterion`: `relative`, `at_most`, `at_least` or `info`.
    pub criterion: String,
    /// `limit`: the tolerance (-), the bound or the threshold; `NaN` for `info`.
    #[serde(serialize_with = "sci")]
    pub limit: Real,
    /// `pass`: `true` when the check holds.
    pub pass: bool,
}

impl From<&Check> for CheckRow {
    fn from(c: &Check) -> CheckRow {
        use super::compare::Criterion;
        let (criterion, limit) = match c.criterion {
            Criterion::Relative { tolerance } => ("relative", tolerance),
            Criterion::AtMost { bound } => ("at_most", bound),
            Criterion::AtLeast { threshold } => ("at_least", threshold),
            Criterion::Info => ("info", f64::NAN),
        };
        CheckRow {
            case: c.case.clone(),
            quantity: c.quantity.clone(),
            bdem: c.bdem,
            peer: c.peer,
            error: c.error,
            criterion: criterion.into(),
            limit,
            pass: c.pass,
        }
    }
}

/// The table as CSV ([`CheckRow`]): case, quantity, bdem, peer, error, criterion, limit, pass.
pub fn results_csv(checks: &[Check]) -> String {
    write_table(columns::<CheckRow>(), checks.iter().map(CheckRow::from))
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
    render(&fig, path, 1000, 640).map_err(|e| ValidateError::Io(IoError::at(path, e)))
}

fn write(path: &Path, bytes: &[u8]) -> Result<(), ValidateError> {
    write_atomic(path, bytes).map_err(|e| ValidateError::Io(IoError::at(path, e)))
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
    let io = |p: &Path, e: std::io::Error| ValidateError::Io(IoError::at(p, e));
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
    std::fs::create_dir_all(dir).map_err(|e| ValidateError::Io(IoError::at(dir, e)))?;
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
    std::fs::create_dir_all(dir).map_err(|e| ValidateError::Io(IoError::at(dir, e)))?;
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

/// The table header block of a report: peer version, binary and date.
pub fn report_header(peer_line: &str) -> String {
    format!("bdem validate: bdem {} against {peer_line}, {}\n", env!("CARGO_PKG_VERSION"), utc_now())
}

#[cfg(test)]
mod tests;
