//! The study's figures (PNG and SVG, drawn with [`crate::output::plot`]):
//!
//! * Fig. 2 (`[figure2]`): the sample at the chosen strains, particles as circles, broken
//!   bonds marked (red: tension, blue: shear), from the VTK frames recorded for that one
//!   run ([`crate::output::render::render_at_strain`]);
//! * Fig. 3 (`[[figure3]]`): stress-strain curves, a thin line per realization, a thick
//!   mean (the realizations interpolated on a common strain grid, up to the smallest final
//!   strain among them), a dot at the mean peak (mean eps at peak, mean sigma_c);
//! * Fig. 4 (`[[figure4]]`): sigma_c or E against an axis, one point per run (or per
//!   combination: the mean of its realizations, `points = "means"`), coloured by another
//!   axis, in one panel or one per value of a third (`per`).
//!
//! Where a figure asks for an axis value the study does not have (a `--subset`), the
//! nearest value present is used and the caption says so.

use super::regression::{distinct, response};
use super::spec::{fmt_value, same_value, Figure4Spec, Points, Quantity, StudySpec};
use super::store::{RunRow, Store};
use crate::deck::StressSource;
use crate::output::csv::{read_stress_strain, CsvError, StressStrainRow};
use crate::output::plot::{render, Figure, Marker, PlotError, Series};
use crate::output::render::RenderError;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// One drawn figure: its name, caption and files.
#[derive(Clone, Debug, PartialEq)]
pub struct Drawn {
    /// File stem.
    pub name: String,
    /// What it shows (and any substitution of values).
    pub caption: String,
    /// The PNG and SVG files.
    pub files: Vec<PathBuf>,
}

/// Colours of successive values (colour-blind-safe, Okabe & Ito, then greys).
pub const PALETTE: [(u8, u8, u8); 8] = [
    (0, 114, 178),
    (213, 94, 0),
    (0, 158, 115),
    (204, 121, 167),
    (230, 159, 0),
    (86, 180, 233),
    (0, 0, 0),
    (120, 120, 120),
];

fn lighter(c: (u8, u8, u8)) -> (u8, u8, u8) {
    let f = |x: u8| (x as u16 + 2 * 255).div_euclid(3) as u8;
    (f(c.0), f(c.1), f(c.2))
}

/// The value of `values` nearest to `target`.
pub fn nearest(values: &[f64], target: f64) -> Option<f64> {
    values.iter().copied().min_by(|a, b| (a - target).abs().total_cmp(&(b - target).abs()))
}

/// The id of the Fig. 2 run among the study's axis values (nearest values of `at`,
/// realization min(realization, R)), and a note if a value was substituted.
pub fn figure2_run(spec: &StudySpec) -> Option<(String, String)> {
    let f = spec.figure2.as_ref()?;
    let mut parts = Vec::new();
    let mut notes = Vec::new();
    for a in &spec.axes {
        let v = match f.at.get(&a.name) {
            Some(&want) => {
                let v = nearest(&a.values, want)?;
                if !same_value(v, want) {
                    notes.push(format!("{} = {} instead of {}", a.name, fmt_value(v), fmt_value(want)));
                }
                v
            }
            None => a.values[0],
        };
        parts.push(format!("{}={}", a.name, fmt_value(v)));
    }
    let r = f.realization.min(spec.realizations);
    if r != f.realization {
        notes.push(format!("realization {r} instead of {}", f.realization));
    }
    Some((format!("{}__r{r}", parts.join("__")), notes.join(", ")))
}

/// The columns of a run's `stress_strain.csv` the study reads: the strain, the stress
/// `source` (MPa, as the figures draw it), both walls' stresses (Pa); the bottom wall's
/// is None for runs recorded before bdem kept it (their file has no such column).
pub struct RunCurve {
    /// eps_yy (-).
    pub eps: Vec<f64>,
    /// The study's stress (MPa).
    pub stress_mpa: Vec<f64>,
    /// sigma_yy of the top wall (Pa).
    pub top_wall_pa: Vec<f64>,
    /// sigma_yy of the bottom wall (Pa), if recorded.
    pub bottom_wall_pa: Option<Vec<f64>>,
}

/// Reads [`RunCurve`] from `run_dir/stress_strain.csv` ([`read_stress_strain`]: columns
/// by header name).
pub fn read_run_curve(run_dir: &Path, source: StressSource) -> Result<RunCurve, CsvError> {
    let rows = read_stress_strain(run_dir)?;
    let stress = |r: &StressStrainRow| match source {
        StressSource::Contacts => r.sigma_yy_contacts_pa,
        StressSource::Wall => r.sigma_yy_wall_pa,
    };
    Ok(RunCurve {
        eps: rows.iter().map(|r| r.eps_yy).collect(),
        stress_mpa: rows.iter().map(|r| stress(r) / 1e6).collect(),
        top_wall_pa: rows.iter().map(|r| r.sigma_yy_wall_pa).collect(),
        bottom_wall_pa: rows.iter().map(|r| r.sigma_yy_bottom_wall_pa).collect(),
    })
}

/// (eps, the stress `source` in MPa) of a run's curve ([`read_run_curve`]).
pub fn read_curve(run_dir: &Path, source: StressSource) -> Result<(Vec<f64>, Vec<f64>), CsvError> {
    read_run_curve(run_dir, source).map(|c| (c.eps, c.stress_mpa))
}

/// Linear interpolation of (x ascending, y) at `x0`.
fn interp(x: &[f64], y: &[f64], x0: f64) -> f64 {
    let k = x.partition_point(|&v| v < x0);
    if k == 0 {
        return y[0];
    }
    if k >= x.len() {
        return y[x.len() - 1];
    }
    let (xa, xb) = (x[k - 1], x[k]);
    if xb <= xa {
        return y[k];
    }
    y[k - 1] + (y[k] - y[k - 1]) * (x0 - xa) / (xb - xa)
}

fn both(dir: &Path, name: &str) -> [PathBuf; 2] {
    [dir.join(format!("{name}.png")), dir.join(format!("{name}.svg"))]
}

/// Why a figure could not be made.
#[derive(Debug, thiserror::Error)]
pub enum FigureError {
    /// A run's curve could not be read.
    #[error(transparent)]
    Curve(#[from] CsvError),
    /// The plotting failed.
    #[error("cannot draw {path}: {source}")]
    Draw {
        /// The figure's file.
        path: String,
        /// The cause.
        source: PlotError,
    },
    /// A picture of the Fig. 2 run could not be drawn.
    #[error(transparent)]
    Render(#[from] RenderError),
    /// A drawn picture could not be copied to the figures folder.
    #[error("cannot copy {from} to {to}: {source}")]
    Copy {
        /// The picture drawn.
        from: String,
        /// Where it goes.
        to: String,
        /// The cause.
        source: std::io::Error,
    },
    /// The figure names an axis the study does not have (a study file that passed
    /// `StudySpec::validate` always has it).
    #[error("unknown axis {0:?}")]
    UnknownAxis(String),
}

fn draw(fig: &Figure, dir: &Path, name: &str) -> Result<Vec<PathBuf>, FigureError> {
    let files = both(dir, name);
    for p in &files {
        render(fig, p, 1000, 700).map_err(|source| FigureError::Draw { path: p.display().to_string(), source })?;
    }
    Ok(files.to_vec())
}

/// Fig. 2: the pictures of the Fig. 2 run, if it is complete and has frames.
pub fn figure2(store: &Store, out: &Path) -> Result<Option<Drawn>, FigureError> {
    let spec = &store.spec;
    let Some(f) = &spec.figure2 else { return Ok(None) };
    let Some((id, note)) = figure2_run(spec) else { return Ok(None) };
    let run = store.run_dir(&id);
    if !run.join(super::store::RESULT_FILE).exists() || !run.join("vtk").join("series.pvd").exists() {
        return Ok(None);
    }
    let mut files = Vec::new();
    let mut used = Vec::new();
    for &e in &f.strains {
        let r = crate::output::render::render_at_strain(&run, e, 900)?;
        let (png, svg, eps) = (r.png, r.svg, r.frame_strain);
        let stem = format!("fig2_eps_{e:.3}");
        for (from, ext) in [(png, "png"), (svg, "svg")] {
            let to = out.join(format!("{stem}.{ext}"));
            std::fs::copy(&from, &to).map_err(|source| FigureError::Copy {
                from: from.display().to_string(),
                to: to.display().to_string(),
                source,
            })?;
            let _ = std::fs::remove_file(&from);
            files.push(to);
        }
        used.push(format!("{e} (frame at {eps:.4})"));
    }
    let mut caption = format!("run {id} at eps = {}", used.join(", "));
    if !note.is_empty() {
        caption.push_str(&format!("; nearest in this study: {note}"));
    }
    Ok(Some(Drawn { name: "fig2".into(), caption, files }))
}

/// Fig. 3 panels.
pub fn figure3(store: &Store, rows: &[RunRow], out: &Path) -> Result<Vec<Drawn>, FigureError> {
    let spec = &store.spec;
    let source = spec.base_deck().map(|d| d.measure.stress_source).unwrap_or(StressSource::Contacts);
    let mut drawn = Vec::new();
    for f in &spec.figure3 {
        let vary = spec.axis_named(&f.vary).ok_or_else(|| FigureError::UnknownAxis(f.vary.clone()))?;
        // The fixed value of every other axis: asked (nearest present) or the first present.
        let mut fixed: BTreeMap<String, f64> = BTreeMap::new();
        let mut notes = Vec::new();
        for a in spec.axes.iter().filter(|a| a.name != f.vary) {
            let present = distinct(rows, &a.name);
            let Some(v) = (match f.fixed.get(&a.name) {
                Some(&w) => nearest(&present, w),
                None => present.first().copied(),
            }) else {
                continue;
            };
            if let Some(&w) = f.fixed.get(&a.name) {
                if !same_value(v, w) {
                    notes.push(format!("{} = {} instead of {}", a.name, fmt_value(v), fmt_value(w)));
                }
            }
            fixed.insert(a.name.clone(), v);
        }
        let sel: Vec<&RunRow> = rows.iter().filter(|r| fixed.iter().all(|(n, &v)| same_value(r.value(n), v))).collect();
        let mut curves: Vec<(Vec<f64>, Vec<f64>)> = Vec::new();
        let mut series_meta = Vec::new();
        let mut markers = Vec::new();
        let mut means: Vec<(f64, Vec<f64>, Vec<f64>, usize)> = Vec::new();
        for (k, v) in vary.values.iter().enumerate() {
            let group: Vec<&&RunRow> = sel.iter().filter(|r| same_value(r.value(&vary.name), *v)).collect();
            if group.is_empty() {
                continue;
            }
            let color = PALETTE[k % PALETTE.len()];
            let mut gc = Vec::new();
            for r in &group {
                let c = read_curve(&store.run_dir(&r.id), source)?;
                if !c.0.is_empty() {
                    gc.push(c);
                }
            }
            if gc.is_empty() {
                continue;
            }
            let end = gc.iter().map(|c| *c.0.last().expect("non-empty")).fold(f64::INFINITY, f64::min);
            let step = spec.base_deck().map(|d| d.loading.record_every_strain).unwrap_or(1e-4);
            let npts = ((end / step).floor() as usize).max(1) + 1;
            let grid: Vec<f64> = (0..npts).map(|i| (i as f64 * step).min(end)).collect();
            let mean: Vec<f64> =
                grid.iter().map(|&e| gc.iter().map(|c| interp(&c.0, &c.1, e)).sum::<f64>() / gc.len() as f64).collect();
            let ep = group.iter().map(|r| r.eps_at_peak).sum::<f64>() / group.len() as f64;
            let sp = group.iter().map(|r| r.sigma_c_pa / 1e6).sum::<f64>() / group.len() as f64;
            markers.push(Marker { label: String::new(), x: ep, y: sp, color });
            for c in gc {
                series_meta.push((curves.len(), lighter(color), 1u32, String::new()));
                curves.push(c);
            }
            means.push((*v, grid, mean, group.len()));
        }
        let mut series: Vec<Series> = series_meta
            .iter()
            .map(|(i, color, w, label)| Series {
                label: label.clone(),
                x: &curves[*i].0,
                y: &curves[*i].1,
                width: *w,
                color: *color,
            })
            .collect();
        for (v, grid, mean, n) in &means {
            let k = vary.values.iter().position(|w| same_value(*w, *v)).unwrap_or(0);
            series.push(Series {
                label: format!("{} = {} (mean of {n})", vary.label(), fmt_value(*v)),
                x: grid,
                y: mean,
                width: 3,
                color: PALETTE[k % PALETTE.len()],
            });
        }
        let fixed_txt: Vec<String> = fixed.iter().map(|(n, v)| format!("{n} = {}", fmt_value(*v))).collect();
        let title = format!("{}: {} varied, {}", f.name, vary.name, fixed_txt.join(", "));
        let fig = Figure {
            title: title.clone(),
            x_label: "eps_yy".into(),
            y_label: "sigma_yy (MPa)".into(),
            series,
            markers,
            lines: Vec::new(),
            x_range: Some((0.0, f.eps_max.unwrap_or(0.1))),
            y_range: None,
        };
        if means.is_empty() {
            continue;
        }
        let files = draw(&fig, out, &f.name)?;
        let mut caption =
            format!("{title}; thin lines: realizations, thick: their mean, dots: mean (eps at peak, sigma_c)");
        if !notes.is_empty() {
            caption.push_str(&format!("; nearest in this study: {}", notes.join(", ")));
        }
        drawn.push(Drawn { name: f.name.clone(), caption, files });
    }
    Ok(drawn)
}

/// The points of one Fig. 4 panel: (x, y, colour value), one per run or, with
/// `points = "means"`, one per combination of the axes (the mean of its realizations'
/// values; runs without a value, an E that is no modulus, left out).
pub fn figure4_points(f: &Figure4Spec, rows: &[&RunRow]) -> Vec<(f64, f64, f64)> {
    let per_run = rows.iter().filter_map(|r| response(r, f.y).map(|y| (r, y)));
    match f.points {
        Points::Runs => per_run.map(|(r, y)| (r.value(&f.x), y, r.value(&f.color))).collect(),
        Points::Means => {
            let mut groups: BTreeMap<String, (f64, f64, f64, usize)> = BTreeMap::new();
            for (r, y) in per_run {
                let key: Vec<String> = r.values.iter().map(|(k, v)| format!("{k}={v}")).collect();
                let g = groups.entry(key.join(",")).or_insert((r.value(&f.x), 0.0, r.value(&f.color), 0));
                g.1 += y;
                g.3 += 1;
            }
            groups.into_values().map(|(x, sum, c, n)| (x, sum / n as f64, c)).collect()
        }
    }
}

/// Fig. 4 panels.
pub fn figure4(spec: &StudySpec, rows: &[RunRow], out: &Path) -> Result<Vec<Drawn>, FigureError> {
    let mut drawn = Vec::new();
    for f in &spec.figure4 {
        let x = spec.axis_named(&f.x).ok_or_else(|| FigureError::UnknownAxis(f.x.clone()))?;
        let c = spec.axis_named(&f.color).ok_or_else(|| FigureError::UnknownAxis(f.color.clone()))?;
        // The panels: one, or one per value of `per` present in the rows.
        let panels: Vec<Option<(String, f64)>> = match &f.per {
            None => vec![None],
            Some(p) => distinct(rows, p).into_iter().map(|v| Some((p.clone(), v))).collect(),
        };
        for panel in panels {
            let sel: Vec<&RunRow> =
                rows.iter().filter(|r| panel.as_ref().is_none_or(|(p, v)| same_value(r.value(p), *v))).collect();
            let pts = figure4_points(f, &sel);
            let mut markers = Vec::new();
            for (k, cv) in c.values.iter().enumerate() {
                let color = PALETTE[k % PALETTE.len()];
                let at: Vec<&(f64, f64, f64)> = pts.iter().filter(|p| same_value(p.2, *cv)).collect();
                if at.is_empty() {
                    continue;
                }
                // The legend entry (not drawn: NaN position), then the points.
                markers.push(Marker {
                    label: format!("{} = {}", c.label(), fmt_value(*cv)),
                    x: f64::NAN,
                    y: f64::NAN,
                    color,
                });
                markers.extend(at.into_iter().map(|&(px, py, _)| Marker { label: String::new(), x: px, y: py, color }));
            }
            if markers.is_empty() {
                continue;
            }
            let what = match f.y {
                Quantity::SigmaC => "sigma_c",
                Quantity::E => "E",
            };
            let (each, detail) = match f.points {
                Points::Runs => ("one point per run", ""),
                Points::Means => ("combination means", " (one point per combination: the mean of its realizations)"),
            };
            let (name, at) = match &panel {
                None => (f.name.clone(), String::new()),
                Some((p, v)) => (format!("{}_{p}_{}", f.name, fmt_value(*v)), format!(" at {p} = {}", fmt_value(*v))),
            };
            let title = format!("{}: {what} versus {}{at}, {each}", f.name, x.name);
            let fig = Figure {
                title: title.clone(),
                x_label: x.label().to_string(),
                y_label: f.y.label().into(),
                series: Vec::new(),
                markers,
                lines: Vec::new(),
                x_range: None,
                y_range: None,
            };
            let files = draw(&fig, out, &name)?;
            drawn.push(Drawn { name, caption: format!("{title}{detail}, coloured by {}", c.name), files });
        }
    }
    Ok(drawn)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Per run, each run is a point; as means, one point per combination, the mean of
    /// its realizations' values, a run without a value (no E) left out of its mean.
    #[test]
    fn figure4_points_runs_and_means() {
        let row = |mu: f64, k_t: f64, r: u32, sc: f64, e: Option<f64>| {
            let mut row: RunRow = serde_json::from_value(serde_json::json!({
                "id": format!("mu={mu}__k_t={k_t}__r{r}"), "index": 0, "realization": r, "seed": r,
                "values": {"mu": mu, "k_t": k_t}, "n_particles": 10, "youngs_modulus_pa": null,
                "sigma_c_pa": sc * 1e6, "eps_at_peak": 0.05, "peak_at_end_of_curve": false, "e_fit_points": 5,
                "n_bonds_formed": 1, "broken_tension": 0, "broken_shear": 0, "broken_before_loading_tension": 0,
                "broken_before_loading_shear": 0, "final_eps_yy": 0.1, "dt_s": 1e-9, "wall_speed_m_per_s": 0.2,
                "steps_total": 1, "wall_s": 1.0, "backend": "cpu", "deck_hash": "", "bdem_version": "", "git_commit": null
            }))
            .unwrap();
            row.youngs_modulus_pa = e.map(|x| x * 1e9);
            row
        };
        let rows = [
            row(0.0, 1.0, 1, 10.0, Some(2.0)),
            row(0.0, 1.0, 2, 20.0, None),
            row(0.5, 1.0, 1, 30.0, Some(4.0)),
            row(0.5, 0.1, 1, 5.0, Some(1.0)),
        ];
        let refs: Vec<&RunRow> = rows.iter().collect();
        let mut f = Figure4Spec {
            name: "f".into(),
            x: "mu".into(),
            y: Quantity::SigmaC,
            color: "k_t".into(),
            per: None,
            points: Points::Runs,
        };
        assert_eq!(figure4_points(&f, &refs).len(), 4);
        f.points = Points::Means;
        let mut m = figure4_points(&f, &refs);
        m.sort_by(|a, b| (a.0, a.2).partial_cmp(&(b.0, b.2)).unwrap());
        assert_eq!(m, vec![(0.0, 15.0, 1.0), (0.5, 5.0, 0.1), (0.5, 30.0, 1.0)]);
        f.y = Quantity::E;
        let mut m = figure4_points(&f, &refs);
        m.sort_by(|a, b| (a.0, a.2).partial_cmp(&(b.0, b.2)).unwrap());
        assert_eq!(m, vec![(0.0, 2.0, 1.0), (0.5, 1.0, 0.1), (0.5, 4.0, 1.0)]);
    }

    #[test]
    fn interpolation_and_nearest() {
        let x = [0.0, 1.0, 2.0];
        let y = [0.0, 10.0, 0.0];
        assert_eq!(interp(&x, &y, 0.5), 5.0);
        assert_eq!(interp(&x, &y, 1.5), 5.0);
        assert_eq!(interp(&x, &y, 3.0), 0.0);
        assert_eq!(nearest(&[0.0, 0.3], 0.1), Some(0.0));
        assert_eq!(nearest(&[0.0, 0.3], 0.2), Some(0.3));
    }

    #[test]
    fn figure2_run_of_the_paper_and_of_a_subset() {
        let mut s = StudySpec::load("paper").unwrap();
        assert_eq!(figure2_run(&s).unwrap(), ("d_crit=0.05__k_t=1__mu=0.1__r1".to_string(), String::new()));
        s.apply_subset("mu=0,0.5").unwrap();
        let (id, note) = figure2_run(&s).unwrap();
        assert_eq!(id, "d_crit=0.05__k_t=1__mu=0__r1");
        assert_eq!(note, "mu = 0 instead of 0.1");
    }
}
