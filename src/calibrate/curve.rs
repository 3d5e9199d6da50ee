//! A measured stress-strain curve as the target (`[target_curve]`): the lab curve read
//! from a CSV file, its ascending branch up to the peak reduced to `points` targets of
//! the stress at a strain, so the calibration fits the mean curve of the runs to it with
//! the machinery of the scalar targets.
//!
//! ```toml
//! [target_curve]
//! file = "lab.csv"          # strain and stress columns, a header line first
//! strain_unit = "%"         # "-" (default) or "%"
//! stress_unit = "MPa"       # Pa kPa MPa (default) GPa
//! strain_column = "strain"  # optional: by header name (default: the first column)
//! stress_column = "stress"  # optional (default: the second column)
//! points = 8                # points on the branch (3..=32, default 8)
//! tolerance = 0.1           # each point's mean stress within 10 % (default)
//! ```
//!
//! **The points.** sigma_p is the curve's largest stress (its first occurrence) and
//! eps_p its strain. Point k (k = 1..K) is where the curve, rising from its start, first
//! reaches the stress f_k sigma_p with f_k = k / K (linear interpolation between the two
//! rows around that crossing; the last point is the peak itself). Each point becomes a
//! target `stress_at_strain_pa` at strain eps_k of value f_k sigma_p with the curve's
//! tolerance: a point meets the curve when its mean stress at every eps_k is within the
//! tolerance. Points at fixed fractions of the peak keep the low, seating part of the
//! curve (where relative errors are large and meaningless) out of all but the first point.

use super::error::CalibError;
use super::quantity::{Quantity, Target, MAX_TOLERANCE};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Fewest and most points on a curve.
pub const POINTS_RANGE: (usize, usize) = (3, 32);

/// `[target_curve]`: a measured curve as the target.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TargetCurve {
    /// The CSV file (relative to the calibration file's folder).
    pub file: PathBuf,
    /// Unit of the strain column: "-" (default) or "%".
    #[serde(default = "default_strain_unit")]
    pub strain_unit: String,
    /// Unit of the stress column: "Pa", "kPa", "MPa" (default) or "GPa".
    #[serde(default = "default_stress_unit")]
    pub stress_unit: String,
    /// Header name of the strain column (default: the first column).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub strain_column: Option<String>,
    /// Header name of the stress column (default: the second column).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stress_column: Option<String>,
    /// Points on the ascending branch (3..=32, default 8).
    #[serde(default = "default_points")]
    pub points: usize,
    /// Relative tolerance of each point's stress ((0, 0.5], default 0.1).
    #[serde(default = "default_tolerance")]
    pub tolerance: f64,
}

fn default_strain_unit() -> String {
    "-".into()
}

fn default_stress_unit() -> String {
    "MPa".into()
}

fn default_points() -> usize {
    8
}

fn default_tolerance() -> f64 {
    0.1
}

fn bad(key: &str, value: impl Into<String>, allowed: impl Into<String>) -> CalibError {
    CalibError::value(format!("target_curve.{key}"), value, allowed)
}

impl TargetCurve {
    /// The curve's targets, in the order of rising stress; `eps_max` is the base deck's
    /// end of compression (the peak must lie before it).
    pub fn targets(&self, eps_max: f64) -> Result<Vec<Target>, CalibError> {
        let strain_factor = match self.strain_unit.as_str() {
            "-" => 1.0,
            "%" => 1e-2,
            u => return Err(bad("strain_unit", format!("{u:?}"), "\"-\" or \"%\"")),
        };
        let units = Quantity::StressAtStrainPa.units();
        if !units.iter().any(|u| u.0 == self.stress_unit) {
            let names: Vec<String> = units.iter().map(|u| format!("{:?}", u.0)).collect();
            return Err(bad("stress_unit", format!("{:?}", self.stress_unit), names.join(", ")));
        }
        let (lo, hi) = POINTS_RANGE;
        if !(lo..=hi).contains(&self.points) {
            return Err(bad("points", self.points.to_string(), format!("an integer in {lo}..={hi}")));
        }
        if !(self.tolerance.is_finite() && self.tolerance > 0.0 && self.tolerance <= MAX_TOLERANCE) {
            return Err(bad(
                "tolerance",
                self.tolerance.to_string(),
                format!("a relative tolerance in (0, {}]", MAX_TOLERANCE),
            ));
        }
        let text = std::fs::read_to_string(&self.file).map_err(|e| {
            bad("file", self.file.display().to_string(), format!("a readable CSV file of strain and stress ({e})"))
        })?;
        // Strains in SI; stresses stay in the file's unit (the targets' unit).
        let (eps, sigma) = self.columns(&text)?;
        let eps: Vec<f64> = eps.iter().map(|e| e * strain_factor).collect();
        let file = || self.file.display().to_string();
        let peak = (0..sigma.len()).fold(0, |b, i| if sigma[i] > sigma[b] { i } else { b });
        let sigma_p = sigma[peak];
        if sigma_p.is_nan() || sigma_p <= 0.0 {
            return Err(bad("file", file(), "a curve whose largest stress is positive"));
        }
        if eps[peak] * (1.0 - self.tolerance) >= eps_max {
            return Err(bad(
                "file",
                file(),
                format!(
                    "a curve peaking before the compression's end, loading.eps_max = {eps_max} of the base deck (its \
                     peak is at strain {})",
                    eps[peak]
                ),
            ));
        }
        let mut out = Vec::with_capacity(self.points);
        for k in 1..=self.points {
            let f = k as f64 / self.points as f64;
            let level = f * sigma_p;
            let at = if k == self.points {
                eps[peak]
            } else {
                let j = (0..=peak).find(|&j| sigma[j] >= level).expect("the peak reaches every level");
                if j == 0 {
                    eps[0]
                } else {
                    let (e0, e1, s0, s1) = (eps[j - 1], eps[j], sigma[j - 1], sigma[j]);
                    e0 + (e1 - e0) * (level - s0) / (s1 - s0)
                }
            };
            if at.is_nan() || at <= 0.0 {
                return Err(bad(
                    "file",
                    file(),
                    format!(
                        "a curve at positive strain where it reaches {:.0} % of its peak (it is at {at})",
                        100.0 * f
                    ),
                ));
            }
            out.push(Target {
                quantity: Quantity::StressAtStrainPa,
                value: level,
                unit: self.stress_unit.clone(),
                tolerance: self.tolerance,
                strain: Some(at),
                curve: Some(self.file.display().to_string()),
            });
        }
        Ok(out)
    }

    /// The strain and stress columns of the file (in the file's units): a header line,
    /// then rows of numbers, read by the csv crate (fields trimmed, quoted fields and
    /// headers as CSV quotes them, rows of any length); `#` lines and blank lines are
    /// skipped.
    fn columns(&self, text: &str) -> Result<(Vec<f64>, Vec<f64>), CalibError> {
        let file = self.file.display().to_string();
        let mut reader = ::csv::ReaderBuilder::new()
            .has_headers(false)
            .flexible(true)
            .trim(::csv::Trim::All)
            .comment(Some(b'#'))
            .from_reader(text.as_bytes());
        let mut records = Vec::new();
        for r in reader.records() {
            let r = r.map_err(|e| bad("file", &file, format!("a CSV file of strain and stress ({e})")))?;
            // A line of blanks, or a comment after blanks (the reader skips `#` in column 1 only).
            if r.iter().all(str::is_empty) || r.get(0).is_some_and(|c| c.starts_with('#')) {
                continue;
            }
            let line = r.position().map_or(0, |p| p.line());
            records.push((line, r));
        }
        let mut lines = records.into_iter();
        let (_, header) = lines.next().ok_or_else(|| bad("file", &file, "a CSV file with a header line and rows"))?;
        let names: Vec<&str> = header.iter().collect();
        let pick = |name: &Option<String>, key: &str, default: usize| -> Result<usize, CalibError> {
            match name {
                None if names.len() > default => Ok(default),
                None => Err(bad("file", &file, "a CSV file with at least two columns")),
                Some(n) => names
                    .iter()
                    .position(|h| h == n)
                    .ok_or_else(|| bad(key, format!("{n:?}"), format!("a column of {file}: {}", names.join(", ")))),
            }
        };
        let (ie, is) = (pick(&self.strain_column, "strain_column", 0)?, pick(&self.stress_column, "stress_column", 1)?);
        let (mut eps, mut sigma) = (Vec::new(), Vec::new());
        for (n, cells) in lines {
            let num = |i: usize| -> Result<f64, CalibError> {
                let c = cells.get(i).unwrap_or("");
                c.parse::<f64>()
                    .ok()
                    .filter(|x| x.is_finite())
                    .ok_or_else(|| bad("file", &file, format!("rows of numbers: line {n}, column {}, is `{c}`", i + 1)))
            };
            let (e, s) = (num(ie)?, num(is)?);
            if eps.last().is_some_and(|&last| e < last) {
                return Err(bad(
                    "file",
                    &file,
                    format!("strains that do not decrease: line {n} has {e} after {}", eps[eps.len() - 1]),
                ));
            }
            eps.push(e);
            sigma.push(s);
        }
        if eps.len() < 2 {
            return Err(bad("file", &file, "a curve of at least 2 rows"));
        }
        Ok((eps, sigma))
    }
}

/// Resolves a relative `file` against the calibration file's folder.
pub fn resolve_file(curve: &mut TargetCurve, dir: Option<&Path>) {
    if let Some(d) = dir {
        if curve.file.is_relative() {
            curve.file = d.join(&curve.file);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn curve(dir: &Path, text: &str) -> TargetCurve {
        let f = dir.join("lab.csv");
        std::fs::write(&f, text).unwrap();
        TargetCurve {
            file: f,
            strain_unit: "%".into(),
            stress_unit: "MPa".into(),
            strain_column: None,
            stress_column: None,
            points: 4,
            tolerance: 0.1,
        }
    }

    /// A linear rise to 100 MPa at 2 %, then a fall: the points at 25, 50, 75, 100 MPa lie
    /// at 0.5, 1, 1.5, 2 % (the interpolation on a line is exact up to rounding).
    #[test]
    fn points_at_fractions_of_the_peak() {
        let d = tempfile::tempdir().unwrap();
        let c = curve(d.path(), "strain,stress\n# lab test 1\n0,0\n1,50\n2,100\n3,40\n");
        let t = c.targets(0.1).unwrap();
        let got: Vec<(f64, f64)> = t.iter().map(|t| (t.strain.unwrap(), t.value)).collect();
        let want = [(0.005, 25.0), (0.01, 50.0), (0.015, 75.0), (0.02, 100.0)];
        for (g, w) in got.iter().zip(&want) {
            assert!((g.0 - w.0).abs() < 1e-15 && (g.1 - w.1).abs() < 1e-12, "{got:?}");
        }
        assert!(t.iter().all(|t| t.quantity == Quantity::StressAtStrainPa && t.unit == "MPa" && t.tolerance == 0.1));
    }

    /// A header whose names CSV quotes (as spreadsheets write them) names the columns
    /// without its quotes: `strain_column = "eps_yy"` finds `"eps_yy"`, and the points are
    /// those of the same curve unquoted.
    #[test]
    fn a_quoted_header_names_its_columns() {
        let d = tempfile::tempdir().unwrap();
        let plain = curve(d.path(), "eps_yy,sigma_pa\n0,0\n1,50\n2,100\n").targets(0.1).unwrap();
        let mut c = curve(d.path(), "\"eps_yy\",\"sigma_pa\"\n0,0\n1,50\n2,100\n");
        c.strain_column = Some("eps_yy".into());
        c.stress_column = Some("sigma_pa".into());
        assert_eq!(c.targets(0.1).unwrap(), plain);
    }

    /// A quoted field may hold the separator: the column `"stress, MPa"` is one column
    /// (a split on ',' by hand made it two), and quoted numbers read as numbers; a bad row
    /// after a comment line and a blank line is named by its line in the file.
    #[test]
    fn a_quoted_field_may_hold_a_comma() {
        let d = tempfile::tempdir().unwrap();
        let mut c = curve(d.path(), "strain,\"stress, MPa\",note\n0,0,\"seated, then\"\n\"1\",\"50\",x\n2,100,\n");
        c.stress_column = Some("stress, MPa".into());
        let t = c.targets(0.1).unwrap();
        assert_eq!(t.last().map(|t| (t.strain.unwrap(), t.value)), Some((0.02, 100.0)));
        assert_eq!(
            c.columns(&std::fs::read_to_string(&c.file).unwrap()).unwrap(),
            (vec![0.0, 1.0, 2.0], vec![0.0, 50.0, 100.0])
        );
        let c = curve(d.path(), "strain,stress\n  # seating\n\n0,0\n1,x\n");
        let e = c.targets(0.1).unwrap_err().to_string();
        assert!(e.contains("rows of numbers: line 5, column 2, is `x`"), "{e}");
    }

    /// Bad curves are refused with the key, the value and what is allowed.
    #[test]
    fn bad_curves_are_refused() {
        let d = tempfile::tempdir().unwrap();
        let err = |text: &str, f: &dyn Fn(&mut TargetCurve)| {
            let mut c = curve(d.path(), text);
            f(&mut c);
            c.targets(0.1).unwrap_err().to_string()
        };
        let ok = "strain,stress\n0,0\n1,50\n2,100\n";
        let cases: Vec<(String, &str)> = vec![
            (err("strain,stress\n0,0\n1,x\n", &|_| {}), "rows of numbers: line 3, column 2, is `x`"),
            (err("strain,stress\n0,0\n2,1\n1,2\n", &|_| {}), "strains that do not decrease: line 4 has 1 after 2"),
            (err("strain,stress\n0,0\n", &|_| {}), "a curve of at least 2 rows"),
            (err("strain,stress\n0,0\n1,-1\n", &|_| {}), "a curve whose largest stress is positive"),
            (err("strain,stress\n0,0\n20,100\n", &|_| {}), "a curve peaking before the compression's end"),
            (err(ok, &|c| c.points = 2), "target_curve.points` = 2 is not allowed: an integer in 3..=32"),
            (err(ok, &|c| c.strain_unit = "mm".into()), "target_curve.strain_unit` = \"mm\" is not allowed"),
            (
                err(ok, &|c| c.stress_column = Some("load".into())),
                "target_curve.stress_column` = \"load\" is not allowed: a column of",
            ),
        ];
        for (got, want) in cases {
            assert!(got.contains(want), "got: {got}\nwant: {want}");
        }
    }
}
