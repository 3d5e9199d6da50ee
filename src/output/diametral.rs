//! The diametral test's own outputs, beside the files every run writes
//! ([`super::run_dir`]):
//!
//! * `force_displacement.csv`: per record, the platen displacement, the top and bottom
//!   platens' forces, the line load and the Brazilian stress 2F/(pi D t), bonds broken
//!   by mode ([`ForceDisplacementRow`]);
//! * `force_displacement.png`: the curve with its peak;
//! * `disc_final.vtu`: the disc at the end of the test, every bond with its state (VTK,
//!   [`super::vtk::frame_vtu`]);
//! * `disc_broken_bonds.png`: the same drawn, broken bonds coloured by mode (red tension,
//!   blue shear; [`super::render::draw_frame`]).

use super::csv::{columns, sci, write_table};
use super::plot::{render, Figure, Marker, Series};
use crate::protocol::loading::diametral::{tensile_strength, DiametralResults};
use crate::protocol::{Record, RunResult};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// One row of `force_displacement.csv` (SI units; forces per the 2D slice's thickness t).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ForceDisplacementRow {
    /// `displacement_m`: how far the top platen has closed since it touched the disc (m).
    #[serde(serialize_with = "sci")]
    pub displacement_m: f64,
    /// `force_top_n`: the top platen's force F on the disc (N, compression positive).
    #[serde(serialize_with = "sci")]
    pub force_top_n: f64,
    /// `force_bottom_n`: the bottom row's force (N; equals F when the test is quasi-static).
    #[serde(serialize_with = "sci")]
    pub force_bottom_n: f64,
    /// `line_load_n_per_mm`: F / t in N per millimetre of length (ASTM D6175).
    #[serde(serialize_with = "sci")]
    pub line_load_n_per_mm: f64,
    /// `tensile_stress_pa`: 2 F / (pi D t), the elastic disc's tension at its centre (Pa).
    #[serde(serialize_with = "sci")]
    pub tensile_stress_pa: f64,
    /// `broken_tension`: bonds broken in tension since bonding (count).
    pub broken_tension: usize,
    /// `broken_shear`: bonds broken in shear since bonding (count).
    pub broken_shear: usize,
    /// `step`: step number.
    pub step: u64,
    /// `time_s`: simulated time (s).
    #[serde(serialize_with = "sci")]
    pub time_s: f64,
}

impl ForceDisplacementRow {
    /// The row of record `r` of a disc of diameter `d` (m), thickness `t` (m) and initial
    /// platen gap `h0` (m).
    pub fn of(r: &Record, d: f64, t: f64, h0: f64) -> ForceDisplacementRow {
        let f = r.sigma_yy_wall_pa * d * t;
        ForceDisplacementRow {
            displacement_m: r.eps_yy * h0,
            force_top_n: f,
            force_bottom_n: r.sigma_yy_bottom_wall_pa * d * t,
            line_load_n_per_mm: f / (t * 1.0e3),
            tensile_stress_pa: tensile_strength(f, d, t),
            broken_tension: r.broken_tension,
            broken_shear: r.broken_shear,
            step: r.step,
            time_s: r.time_s,
        }
    }
}

/// The rows of `force_displacement.csv`, one per record of the run.
fn rows(r: &RunResult, d: &DiametralResults) -> Vec<ForceDisplacementRow> {
    r.records.iter().map(|x| ForceDisplacementRow::of(x, d.diameter_m, d.thickness_m, r.summary.h0_m)).collect()
}

/// The text of `force_displacement.csv`.
pub fn force_displacement_csv(r: &RunResult, d: &DiametralResults) -> String {
    write_table(columns::<ForceDisplacementRow>(), rows(r, d))
}

/// Draws `force_displacement.png` (displacement in um, force per millimetre of length in
/// N/mm, the D6175 reading) with the peak marked, and `disc_broken_bonds.png` and
/// `disc_final.vtu` into `dir`.
pub fn write_figures(dir: &Path, r: &RunResult, d: &DiametralResults) -> Result<(), super::OutputError> {
    use super::OutputError;
    let plot_err = |p: &Path, e: String| OutputError::Plot { path: p.display().to_string(), message: e };
    let rows = rows(r, d);
    let u: Vec<f64> = rows.iter().map(|x| x.displacement_m * 1e6).collect();
    let top: Vec<f64> = rows.iter().map(|x| x.line_load_n_per_mm).collect();
    let bottom: Vec<f64> = rows.iter().map(|x| x.force_bottom_n / (d.thickness_m * 1e3)).collect();
    let fig = Figure {
        title: format!(
            "diametral test, D = {:.0} um, {} particles: sigma_t = 2F/(pi D t) = {:.2} MPa",
            d.diameter_m * 1e6,
            d.n_particles_in_disc,
            d.tensile_strength_pa / 1e6
        ),
        x_label: "platen displacement (um)".into(),
        y_label: "F / t (N/mm)".into(),
        series: vec![
            Series { label: "bottom row".into(), x: &u, y: &bottom, width: 1, color: (150, 150, 150) },
            Series { label: "top platen".into(), x: &u, y: &top, width: 2, color: (20, 60, 160) },
        ],
        markers: vec![Marker {
            label: format!("peak {:.2} N/mm at {:.2} um", d.line_load_n_per_mm, d.displacement_at_peak_m * 1e6),
            x: d.displacement_at_peak_m * 1e6,
            y: d.line_load_n_per_mm,
            color: (0, 0, 0),
        }],
        lines: Vec::new(),
        x_range: None,
        y_range: None,
    };
    let p = dir.join("force_displacement.png");
    render(&fig, &p, 1000, 700).map_err(|e| plot_err(&p, e.to_string()))?;

    let vtu = super::vtk::frame_vtu(&r.system);
    let p = dir.join("disc_final.vtu");
    super::write_atomic(&p, vtu.as_bytes())
        .map_err(|source| OutputError::Io { path: p.display().to_string(), source })?;
    let frame = super::vtk::Frame::parse(&vtu).map_err(|e| plot_err(&p, e.to_string()))?;
    let p = dir.join("disc_broken_bonds.png");
    let b = &d.broken_in_loading;
    let title =
        format!("end of the test: broken in loading {} in tension (red), {} in shear (blue)", b.tension, b.shear);
    super::render::draw_frame(&frame, &title, &p, 900).map_err(|e| plot_err(&p, e.to_string()))?;
    Ok(())
}
