//! Tables shared by the sections of `report.md`: a fit's coefficients and the numbers in
//! them.

use crate::study::regression::Fit;
use std::fmt::Write;

/// The table of a fit's coefficients (term, estimate, standard error, 95 % CI, p), with a
/// last column of [`crate::study::regression::Coefficient::realizations_for_significance`] when
/// `realizations`.
pub(super) fn coefficient_table(o: &mut String, f: &Fit, realizations: bool) {
    let (extra_head, extra_rule) =
        if realizations { (" realizations for a CI excluding 0 |", "---|") } else { ("", "") };
    let _ =
        writeln!(o, "| term | estimate | std. error | 95 % CI | p |{extra_head}\n|---|---|---|---|---|{extra_rule}");
    for c in &f.coefficients {
        let extra = if realizations {
            format!(" {} |", c.realizations_for_significance.map(|n| n.to_string()).unwrap_or("-".into()))
        } else {
            String::new()
        };
        let _ = writeln!(
            o,
            "| {} | {} | {} | [{}, {}] | {:.4} |{extra}",
            c.term,
            f4(c.estimate),
            f4(c.std_error),
            f4(c.ci95.0),
            f4(c.ci95.1),
            c.p_value
        );
    }
}

/// A number for a table: 4 decimals, or 3 significant in exponent form outside
/// 1e-3 .. 1e5; "n/a" when not finite.
pub(super) fn f4(x: f64) -> String {
    if !x.is_finite() {
        return "n/a".into();
    }
    let a = x.abs();
    if a != 0.0 && !(1e-3..1e5).contains(&a) {
        format!("{x:.3e}")
    } else {
        format!("{x:.4}")
    }
}
