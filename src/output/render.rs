//! `bdem render`: the sample at a chosen strain, drawn as circles with the broken bonds
//! marked (the paper's Fig. 2), from the VTK frames of a run (`--vtk-every`).
//!
//! Material particles are light grey, wall particles dark grey; a bond broken in tension
//! is a red segment, in shear a blue one, drawn between the two centres as they are in the
//! frame. The frame used is the one closest in strain to the request, and the files are
//! named after that frame's strain (`render_eps_0.0018.png` and `.svg`), not the request.
//! A request outside the run's frames (beyond the last frame or before the first, by
//! more than half the strain between two frames) draws the nearest end frame and
//! [`Rendered::outside`] says so; `bdem render` prints it as a note.

use super::csv::{read_table, StressStrainRow};
use super::plot::{render_discs, Disc, PlotError, Segment};
use super::vtk::{Frame, VtkSeries, KIND_BOND_SHEAR, KIND_BOND_TENSION};
use std::path::{Path, PathBuf};

/// Why a run could not be drawn.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RenderError {
    /// The run folder does not exist.
    #[error("run folder {} not found", .0.display())]
    NotFound(PathBuf),
    /// The path exists but is not a folder.
    #[error("{} is not a folder: give the run folder of `bdem run --out DIR`", .0.display())]
    NotAFolder(PathBuf),
    /// The run recorded no VTK frames.
    #[error("{} has no VTK frames: run with --vtk-every N to record them", .0.display())]
    NoFrames(PathBuf),
    /// The requested strain is not a finite number.
    #[error("--strain {0} is out of range: allowed a finite number")]
    BadStrain(f64),
    /// A file of the run could not be read or parsed.
    #[error("{}: {message}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// A picture could not be written.
    #[error("cannot draw {}: {message}", path.display())]
    Draw {
        /// The picture file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
}

/// What [`render_at_strain`] drew.
#[derive(Debug, Clone, PartialEq)]
pub struct Rendered {
    /// The PNG picture.
    pub png: PathBuf,
    /// The SVG picture.
    pub svg: PathBuf,
    /// The strain asked for.
    pub requested: f64,
    /// eps_yy of the frame drawn (the files are named after it).
    pub frame_strain: f64,
    /// eps_yy of the run's first and last frames.
    pub frames_range: (f64, f64),
    /// Strain between two frames (mean; 0 for a single frame).
    pub frame_spacing: f64,
}

impl Rendered {
    /// A note when the request lies outside the run's frames (by more than half the
    /// strain between two frames), naming the frame drawn instead; `None` otherwise.
    pub fn outside(&self) -> Option<String> {
        let (first, last) = self.frames_range;
        let slack = 0.5 * self.frame_spacing;
        if self.requested > last + slack {
            Some(format!(
                "--strain {} is beyond the run's last frame (eps = {last:.4}): drawing that last frame",
                self.requested
            ))
        } else if self.requested < first - slack {
            Some(format!(
                "--strain {} is before the run's first frame (eps = {first:.4}): drawing that first frame",
                self.requested
            ))
        } else {
            None
        }
    }
}

/// The stem of the pictures of the frame at strain `eps` (`render_eps_0.0018`; a
/// negative zero is written as zero).
pub fn file_stem(eps: f64) -> String {
    let e = format!("{eps:.4}");
    let e =
        if e.trim_start_matches('-').chars().all(|c| c == '0' || c == '.') { e.trim_start_matches('-') } else { &e };
    format!("render_eps_{e}")
}

/// Strain of each recorded time, from `stress_strain.csv` (time_s, eps_yy).
fn strain_table(run: &Path) -> Result<Vec<(f64, f64)>, RenderError> {
    let p = run.join("stress_strain.csv");
    let read = |message: String| RenderError::Read { path: p.clone(), message };
    let text = std::fs::read_to_string(&p).map_err(|e| read(format!("cannot read: {e}")))?;
    let rows: Vec<StressStrainRow> = read_table(&text).map_err(|e| read(e.to_string()))?;
    Ok(rows.iter().map(|r| (r.time_s, r.eps_yy)).collect())
}

/// Draws the frame of `run` closest in strain to `strain` into
/// `run/render_eps_<frame strain>.png` and `.svg` ([`file_stem`]).
pub fn render_at_strain(run: &Path, strain: f64, width: u32) -> Result<Rendered, RenderError> {
    if !strain.is_finite() {
        return Err(RenderError::BadStrain(strain));
    }
    if !run.exists() {
        return Err(RenderError::NotFound(run.to_path_buf()));
    }
    if !run.is_dir() {
        return Err(RenderError::NotAFolder(run.to_path_buf()));
    }
    let vtk = run.join("vtk");
    let series = VtkSeries::existing(&vtk);
    if series.is_empty() {
        return Err(RenderError::NoFrames(run.to_path_buf()));
    }
    let table = strain_table(run)?;
    let eps_at = |t: f64| {
        table.iter().min_by(|a, b| (a.0 - t).abs().total_cmp(&(b.0 - t).abs())).map(|r| r.1).unwrap_or(f64::NAN)
    };
    let frames: Vec<(String, f64)> = series.frames().iter().map(|(t, f)| (f.clone(), eps_at(*t))).collect();
    let (file, eps) = frames
        .iter()
        .min_by(|a, b| (a.1 - strain).abs().total_cmp(&(b.1 - strain).abs()))
        .cloned()
        .ok_or(RenderError::NoFrames(run.to_path_buf()))?;
    let first = frames.iter().map(|f| f.1).fold(f64::INFINITY, f64::min);
    let last = frames.iter().map(|f| f.1).fold(f64::NEG_INFINITY, f64::max);
    let frame_spacing = if frames.len() > 1 { (last - first) / (frames.len() - 1) as f64 } else { 0.0 };
    let path = vtk.join(&file);
    let read = |message: String| RenderError::Read { path: path.clone(), message };
    let text = std::fs::read_to_string(&path).map_err(|e| read(format!("cannot read: {e}")))?;
    let frame = Frame::parse(&text).map_err(|e| read(e.to_string()))?;
    let broken = frame.bonds.iter().filter(|b| b.2 == KIND_BOND_TENSION || b.2 == KIND_BOND_SHEAR).count();
    let title = format!("eps_yy = {eps:.4}: {broken} broken bonds (red: tension, blue: shear)");
    let stem = file_stem(eps);
    let png = run.join(format!("{stem}.png"));
    let svg = run.join(format!("{stem}.svg"));
    for p in [&png, &svg] {
        draw_frame(&frame, &title, p, width)
            .map_err(|e| RenderError::Draw { path: p.clone(), message: e.to_string() })?;
    }
    Ok(Rendered { png, svg, requested: strain, frame_strain: eps, frames_range: (first, last), frame_spacing })
}

/// Draws `frame` into `path` (PNG or SVG by the extension), `width` px wide: material
/// particles light grey, wall particles dark grey, bonds broken in tension red and in
/// shear blue, intact bonds not drawn.
pub fn draw_frame(frame: &Frame, title: &str, path: &Path, width: u32) -> Result<(), PlotError> {
    let discs: Vec<Disc> = (0..frame.points.len())
        .map(|k| Disc {
            x: frame.points[k].0,
            y: frame.points[k].1,
            r: frame.radius[k],
            fill: if frame.wall[k] == 1 { (90, 90, 90) } else { (205, 205, 205) },
        })
        .collect();
    let segments: Vec<Segment> = frame
        .bonds
        .iter()
        .filter(|b| b.2 == KIND_BOND_TENSION || b.2 == KIND_BOND_SHEAR)
        .map(|b| Segment {
            x0: frame.points[b.0].0,
            y0: frame.points[b.0].1,
            x1: frame.points[b.1].0,
            y1: frame.points[b.1].1,
            color: if b.2 == KIND_BOND_TENSION { (210, 30, 30) } else { (30, 60, 210) },
            width: 2,
        })
        .collect();
    render_discs(title, &discs, &segments, path, width)
}
