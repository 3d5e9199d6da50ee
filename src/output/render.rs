//! `bdem render`: the sample at a chosen strain, drawn as circles with the broken bonds
//! marked (the paper's Fig. 2), from the VTK frames of a run (`--vtk-every`).
//!
//! Material particles are light grey, wall particles dark grey; a bond broken in tension
//! is a red segment, in shear a blue one, drawn between the two centres as they are in the
//! frame. The frame used is the one closest in strain to the request.

use super::plot::{render_discs, Disc, Segment};
use super::vtk::{Frame, VtkSeries, KIND_BOND_SHEAR, KIND_BOND_TENSION};
use std::path::{Path, PathBuf};

/// Strain of each recorded time, from `stress_strain.csv` (time_s, eps_yy).
fn strain_table(run: &Path) -> Result<Vec<(f64, f64)>, String> {
    let p = run.join("stress_strain.csv");
    let text = std::fs::read_to_string(&p).map_err(|e| format!("cannot read {}: {e}", p.display()))?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or("").split(',').collect();
    let col = |n: &str| header.iter().position(|h| *h == n).ok_or(format!("{} has no column {n}", p.display()));
    let (ce, ct) = (col("eps_yy")?, col("time_s")?);
    lines
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            let num = |k: usize| {
                f.get(k).and_then(|x| x.parse::<f64>().ok()).ok_or(format!("bad row in {}: {l}", p.display()))
            };
            Ok((num(ct)?, num(ce)?))
        })
        .collect()
}

/// Draws the frame of `run` closest to `strain` into `run/render_eps_<strain>.png` and
/// `.svg`; returns the two paths and the strain of the frame used.
pub fn render_at_strain(run: &Path, strain: f64, width: u32) -> Result<(PathBuf, PathBuf, f64), String> {
    let vtk = run.join("vtk");
    let series = VtkSeries::existing(&vtk);
    if series.is_empty() {
        return Err(format!("{} has no VTK frames: run with --vtk-every N to record them", run.display()));
    }
    let table = strain_table(run)?;
    let eps_at = |t: f64| {
        table.iter().min_by(|a, b| (a.0 - t).abs().total_cmp(&(b.0 - t).abs())).map(|r| r.1).unwrap_or(f64::NAN)
    };
    let (file, eps) = series
        .frames()
        .iter()
        .map(|(t, f)| (f.clone(), eps_at(*t)))
        .min_by(|a, b| (a.1 - strain).abs().total_cmp(&(b.1 - strain).abs()))
        .ok_or("no frame")?;
    let path = vtk.join(&file);
    let text = std::fs::read_to_string(&path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    let frame = Frame::parse(&text).map_err(|e| format!("{}: {e}", path.display()))?;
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
    let broken = segments.len();
    let title = format!("eps_yy = {eps:.4}: {broken} broken bonds (red: tension, blue: shear)");
    let stem = format!("render_eps_{strain:.4}");
    let png = run.join(format!("{stem}.png"));
    let svg = run.join(format!("{stem}.svg"));
    for p in [&png, &svg] {
        render_discs(&title, &discs, &segments, p, width).map_err(|e| format!("cannot draw {}: {e}", p.display()))?;
    }
    Ok((png, svg, eps))
}
