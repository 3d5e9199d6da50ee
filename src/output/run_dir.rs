//! The output folder of `bdem run`:
//!
//! * `stress_strain.csv`: one row every `loading.record_every_strain`;
//! * `breaks.csv`: every broken bond (step, time, strain, pair, mode, position);
//! * `summary.json`: E, sigma_c, the time step and its bound, counts, the resolved deck,
//!   seed, versions, deck hash;
//! * `deck.toml`: the resolved deck (runs again as is);
//! * `stress_strain.png`: the curve with the peak and the fitted E line (paper Fig. 3);
//! * the diametral test's force-displacement curve and its disc with the broken bonds
//!   ([`super::diametral`]).

use super::csv::{breaks_csv, stress_strain_csv};
use super::plot::{render, Figure, Line, Marker, Series};
use super::write_atomic;
use crate::deck::StressSource;
use crate::protocol::RunResult;
use std::path::Path;

pub use super::OutputError;

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> OutputError + '_ {
    move |source| OutputError::Io { path: path.display().to_string(), source }
}

/// A run's data files, as `bdem run`, a study and a calibration store them (name, bytes),
/// in the order written: `stress_strain.csv`, `breaks.csv`, (the diametral test's
/// `force_displacement.csv`), `deck.toml`, `summary.json`.
/// The one place that decides what a run folder holds (the figure aside).
pub fn run_files(r: &RunResult) -> Vec<(String, Vec<u8>)> {
    let mut files = vec![
        ("stress_strain.csv".into(), stress_strain_csv(&r.records).into_bytes()),
        ("breaks.csv".into(), breaks_csv(&r.breaks).into_bytes()),
    ];
    if let Some(d) = &r.summary.diametral {
        files.push(("force_displacement.csv".into(), super::diametral::force_displacement_csv(r, d).into_bytes()));
    }
    files.push(("deck.toml".into(), r.summary.deck.to_toml().into_bytes()));
    files.push(("summary.json".into(), super::pretty_json(&r.summary)));
    files
}

/// Writes every output file of a run into `dir` (created if missing): [`run_files`] and
/// `stress_strain.png` (and the diametral test's figures and final VTK frame).
pub fn write_run(dir: &Path, r: &RunResult) -> Result<(), OutputError> {
    std::fs::create_dir_all(dir).map_err(io(dir))?;
    for (name, bytes) in run_files(r) {
        let p = dir.join(name);
        write_atomic(&p, &bytes).map_err(io(&p))?;
    }
    let p = dir.join("stress_strain.png");
    plot_run(&p, r).map_err(|e| OutputError::Plot { path: p.display().to_string(), message: e.to_string() })?;
    if let Some(d) = &r.summary.diametral {
        super::diametral::write_figures(dir, r, d)?;
    }
    Ok(())
}

/// Draws the stress-strain curve of a run (sigma in MPa), its peak and its E line.
pub fn plot_run(path: &Path, r: &RunResult) -> Result<(), super::plot::PlotError> {
    let eps: Vec<f64> = r.records.iter().map(|x| x.eps_yy).collect();
    let sc: Vec<f64> = r.records.iter().map(|x| x.sigma_yy_contacts_pa / 1e6).collect();
    let sw: Vec<f64> = r.records.iter().map(|x| x.sigma_yy_wall_pa / 1e6).collect();
    let s = &r.summary;
    let (main, other, main_label, other_label) = match s.stress_source {
        StressSource::Contacts => (&sc, &sw, "sigma_yy, contacts (P&C)", "sigma_yy, top wall"),
        StressSource::Wall => (&sw, &sc, "sigma_yy, top wall", "sigma_yy, contacts (P&C)"),
    };
    let mut lines = Vec::new();
    if let (Some(e), Some(b)) = (s.youngs_modulus_pa, s.e_fit_intercept_pa) {
        let x0 = (0.25 * s.sigma_c_pa - b) / e;
        let x1 = (0.75 * s.sigma_c_pa - b) / e;
        lines.push(Line {
            label: format!("E = {:.3} GPa (fit, sigma_c/4..3sigma_c/4)", e / 1e9),
            slope: e / 1e6,
            intercept: b / 1e6,
            x0,
            x1,
            color: (200, 30, 30),
        });
    }
    let fig = Figure {
        title: format!(
            "d_crit = {} R_max, k_t/k_r = {}, mu = {}, seed {}, v = {} m/s",
            s.deck.contact.d_crit_over_r_max,
            s.deck.contact.k_t_over_k_r,
            s.deck.contact.mu,
            s.seed,
            s.wall_speed_m_per_s
        ),
        x_label: "eps_yy".into(),
        y_label: "sigma_yy (MPa)".into(),
        series: vec![
            Series { label: other_label.into(), x: &eps, y: other, width: 1, color: (150, 150, 150) },
            Series { label: main_label.into(), x: &eps, y: main, width: 2, color: (20, 60, 160) },
        ],
        markers: vec![Marker {
            label: format!("sigma_c = {:.1} MPa at eps = {:.4}", s.sigma_c_pa / 1e6, s.eps_at_peak),
            x: s.eps_at_peak,
            y: s.sigma_c_pa / 1e6,
            color: (0, 0, 0),
        }],
        lines,
        x_range: None,
        y_range: None,
    };
    render(&fig, path, 1000, 700)
}
