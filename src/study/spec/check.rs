//! [`StudySpec::validate`]: every key of a study file in its range and consistent with
//! the rest (the axes, the base deck with every axis value, the figures, the regression's
//! terms), each refusal naming the key, the value and what is allowed.

use super::error::StudyError;
use super::{
    axis_value, deck_from_table, fmt_value, is_name, same_value, table_get, table_set, StudySpec, MAX_REALIZATIONS,
    MAX_RUNS, STUDY_VERSION,
};

impl StudySpec {
    /// Checks everything that can be checked without running: names, values, references
    /// between sections, the base deck and the deck of each axis value.
    pub fn validate(&self) -> Result<(), StudyError> {
        if self.version != STUDY_VERSION {
            return Err(StudyError::value("version", self.version.to_string(), format!("{STUDY_VERSION}")));
        }
        if self.name.is_empty() || !self.name.chars().all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_') {
            return Err(StudyError::value("name", &self.name, "a non-empty name of letters, digits, `-` and `_`"));
        }
        if self.realizations == 0 || self.realizations > MAX_REALIZATIONS {
            return Err(StudyError::value(
                "realizations",
                self.realizations.to_string(),
                format!("1..={MAX_REALIZATIONS}"),
            ));
        }
        if self.axes.is_empty() {
            return Err(StudyError::value("axis", "(none)", "at least one [[axis]]"));
        }
        let base = self.base_table()?;
        let mut runs: usize = self.realizations as usize;
        for (k, a) in self.axes.iter().enumerate() {
            let key = format!("axis[{k}]");
            if !is_name(&a.name) {
                return Err(StudyError::value(
                    format!("{key}.name"),
                    &a.name,
                    "a short name: lower-case letters, digits and single `_`, starting with a letter",
                ));
            }
            if self.axes[..k].iter().any(|b| b.name == a.name) {
                return Err(StudyError::value(format!("{key}.name"), &a.name, "a name no other axis has"));
            }
            if self.axes[..k].iter().any(|b| b.key == a.key) {
                return Err(StudyError::value(format!("{key}.key"), &a.key, "a deck key no other axis varies"));
            }
            if a.key == "sample.seed" {
                return Err(StudyError::value(
                    format!("{key}.key"),
                    &a.key,
                    "any deck key but sample.seed (realizations set it)",
                ));
            }
            match table_get(&base, &a.key) {
                Some(toml::Value::Float(_)) | Some(toml::Value::Integer(_)) => {}
                _ if is_optional_real(&a.key) => {}
                Some(_) => {
                    return Err(StudyError::value(format!("{key}.key"), &a.key, "a deck key whose value is a number"))
                }
                None => {
                    return Err(StudyError::value(
                        format!("{key}.key"),
                        &a.key,
                        "a numeric deck key, as `bdem presets paper` lists them (section.key)",
                    ))
                }
            }
            if a.values.is_empty() {
                return Err(StudyError::value(format!("{key}.values"), "[]", "at least one value"));
            }
            for (j, &v) in a.values.iter().enumerate() {
                if !v.is_finite() {
                    return Err(StudyError::value(format!("{key}.values[{j}]"), fmt_value(v), "a finite number"));
                }
                if a.values[..j].iter().any(|&w| same_value(v, w)) {
                    return Err(StudyError::value(format!("{key}.values[{j}]"), fmt_value(v), "distinct values"));
                }
                // Each value must give a valid deck.
                let mut t = base.clone();
                table_set(
                    &mut t,
                    &a.key,
                    axis_value(&base, &a.key, v)
                        .map_err(|allowed| StudyError::value(format!("{key}.values[{j}]"), fmt_value(v), allowed))?,
                );
                deck_from_table(&t, &format!("deck with {} = {}", a.key, fmt_value(v)))?;
            }
            runs = runs.saturating_mul(a.values.len());
        }
        if runs > MAX_RUNS {
            return Err(StudyError::value("axis", format!("{runs} runs"), format!("at most {MAX_RUNS} runs")));
        }
        if let Some(f) = &self.figure2 {
            for n in f.at.keys() {
                self.axis(n, "figure2.at")?;
            }
            if f.realization == 0 {
                return Err(StudyError::value("figure2.realization", "0", "1 or more"));
            }
            for (j, &e) in f.strains.iter().enumerate() {
                if !(e.is_finite() && (0.0..=1.0).contains(&e)) {
                    return Err(StudyError::value(format!("figure2.strains[{j}]"), fmt_value(e), "0 <= eps <= 1"));
                }
            }
        }
        for (k, f) in self.figure3.iter().enumerate() {
            check_file_stem(&f.name, &format!("figure3[{k}].name"))?;
            self.axis(&f.vary, &format!("figure3[{k}].vary"))?;
            for n in f.fixed.keys() {
                self.axis(n, &format!("figure3[{k}].fixed"))?;
            }
            if let Some(e) = f.eps_max {
                if !(e.is_finite() && e > 0.0) {
                    return Err(StudyError::value(format!("figure3[{k}].eps_max"), fmt_value(e), "a number > 0"));
                }
            }
        }
        for (k, f) in self.figure4.iter().enumerate() {
            check_file_stem(&f.name, &format!("figure4[{k}].name"))?;
            self.axis(&f.x, &format!("figure4[{k}].x"))?;
            self.axis(&f.color, &format!("figure4[{k}].color"))?;
            if let Some(p) = &f.per {
                self.axis(p, &format!("figure4[{k}].per"))?;
                if *p == f.x {
                    return Err(StudyError::value(
                        format!("figure4[{k}].per"),
                        p,
                        "an axis other than the figure's `x` (one panel per value of it)",
                    ));
                }
            }
        }
        if let Some(r) = &self.regression {
            for (what, terms) in [("sigma_c", &r.sigma_c), ("e", &r.e)] {
                self.check_terms(terms, &format!("regression.{what}"))?;
            }
            for (k, m) in r.panel.iter().enumerate() {
                let key = format!("regression.panel[{k}]");
                if m.name.trim().is_empty() || m.name == "headline" {
                    return Err(StudyError::value(
                        format!("{key}.name"),
                        &m.name,
                        "a non-empty name other than `headline` (the name of the sigma_c and e models)",
                    ));
                }
                if r.panel[..k].iter().any(|o| o.name == m.name && o.quantity == m.quantity) {
                    return Err(StudyError::value(
                        format!("{key}.name"),
                        &m.name,
                        "a name no other panel model of the same quantity has",
                    ));
                }
                self.check_terms(&m.terms, &format!("{key}.terms"))?;
            }
        }
        Ok(())
    }

    /// Checks the regression terms at `key`: their syntax, their axes, and that the axis of
    /// each `ln(name)` has only values > 0.
    fn check_terms(&self, terms: &[String], key: &str) -> Result<(), StudyError> {
        use crate::study::regression::terms::{Factor, Term, TERM_GRAMMAR};
        for (j, t) in terms.iter().enumerate() {
            let key = format!("{key}[{j}]");
            let term = Term::parse(t).map_err(|why| StudyError::value(&key, t, format!("{TERM_GRAMMAR} ({why})")))?;
            for f in &term.factors {
                let axis = self.axis(f.axis(), &key)?;
                if let Factor::Ln(name) = f {
                    if let Some(&v) = axis.values.iter().find(|&&v| v.is_nan() || v <= 0.0) {
                        return Err(StudyError::value(
                            &key,
                            t,
                            format!(
                                "ln(AXIS) only of an axis whose values are all > 0, and axis `{name}` has the value \
                                 {}; use `{name}` or `{name}^2` instead",
                                fmt_value(v)
                            ),
                        ));
                    }
                }
            }
        }
        Ok(())
    }
}

fn check_file_stem(s: &str, key: &str) -> Result<(), StudyError> {
    if s.is_empty() || !s.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-') {
        return Err(StudyError::value(key, s, "a file stem of letters, digits, `-` and `_`"));
    }
    Ok(())
}

/// Deck keys that are optional reals (absent from a resolved deck when unset).
fn is_optional_real(key: &str) -> bool {
    matches!(key, "sample.thickness_m" | "contact.mu_wall" | "time.dt_s" | "walls.radius_m")
}
