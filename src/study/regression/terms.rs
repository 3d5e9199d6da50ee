//! The terms of a regression model: a product of factors, each an axis (`d_crit`), its
//! square (`mu^2`) or its natural logarithm (`ln(d_crit)`): `d_crit`, `mu^2`,
//! `d_crit*k_t`, `k_t*mu^2`, `ln(d_crit)`, `d_crit*k_t*mu`. Whitespace around `*` is
//! allowed. The intercept is implicit in every model.

/// What a term may be, for error messages.
pub const TERM_GRAMMAR: &str =
    "an axis name, `name^2`, `ln(name)`, or a product of those joined by `*` (e.g. `d_crit*k_t`, `k_t*mu^2`)";

/// Why a term does not parse ([`Term::parse`]).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum TermError {
    /// The term is empty (or only whitespace).
    #[error("an empty term")]
    Empty,
    /// A factor that is no axis name, square or logarithm of one.
    #[error("`{0}` is not a factor")]
    NotAFactor(String),
}

/// One factor of a term.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Factor {
    /// The axis value x.
    Linear(String),
    /// x^2.
    Square(String),
    /// ln x (the axis' values must all be > 0).
    Ln(String),
}

impl Factor {
    /// The axis it reads.
    pub fn axis(&self) -> &str {
        match self {
            Factor::Linear(a) | Factor::Square(a) | Factor::Ln(a) => a,
        }
    }

    /// Its value at axis value `x`.
    pub fn eval(&self, x: f64) -> f64 {
        match self {
            Factor::Linear(_) => x,
            Factor::Square(_) => x * x,
            Factor::Ln(_) => x.ln(),
        }
    }

    /// Distinct values of its axis the data must have for the factor to be estimable
    /// apart from the intercept (a square needs 3, as a parabola does).
    pub fn distinct_needed(&self) -> usize {
        match self {
            Factor::Square(_) => 3,
            Factor::Linear(_) | Factor::Ln(_) => 2,
        }
    }
}

/// A parsed term: the text as written and its factors.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Term {
    /// The term as written (trimmed), also its coefficient's name.
    pub text: String,
    /// The factors, multiplied.
    pub factors: Vec<Factor>,
}

fn is_axis_name(s: &str) -> bool {
    let mut c = s.chars();
    matches!(c.next(), Some('a'..='z')) && c.all(|c| matches!(c, 'a'..='z' | '0'..='9' | '_'))
}

impl Term {
    /// Parses a term; the error says what is wrong (the caller adds the key and
    /// [`TERM_GRAMMAR`]).
    pub fn parse(text: &str) -> Result<Term, TermError> {
        let text = text.trim();
        if text.is_empty() {
            return Err(TermError::Empty);
        }
        let mut factors = Vec::new();
        for raw in text.split('*') {
            let f = raw.trim();
            let factor = if let Some(inner) = f.strip_prefix("ln(").and_then(|r| r.strip_suffix(')')) {
                Factor::Ln(inner.trim().to_string())
            } else if let Some(a) = f.strip_suffix("^2") {
                Factor::Square(a.trim().to_string())
            } else {
                Factor::Linear(f.to_string())
            };
            if !is_axis_name(factor.axis()) {
                return Err(TermError::NotAFactor(f.to_string()));
            }
            factors.push(factor);
        }
        Ok(Term { text: text.to_string(), factors })
    }

    /// Its value where the axes have the values `axis_value` gives (for a run,
    /// `|a| row.value(a)`, NaN where the run lacks an axis): the product of its factors.
    pub fn eval(&self, axis_value: impl Fn(&str) -> f64) -> f64 {
        self.factors.iter().map(|f| f.eval(axis_value(f.axis()))).product()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn terms_parse_into_factors() {
        let t = Term::parse(" d_crit * k_t^2*ln(mu) ").unwrap();
        assert_eq!(t.text, "d_crit * k_t^2*ln(mu)");
        assert_eq!(
            t.factors,
            vec![Factor::Linear("d_crit".into()), Factor::Square("k_t".into()), Factor::Ln("mu".into())]
        );
        assert_eq!(Term::parse("mu^2").unwrap().factors, vec![Factor::Square("mu".into())]);
        for bad in ["", "d_crit*", "ln(mu", "mu^3", "2*mu", "exp(mu)"] {
            assert!(Term::parse(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn a_term_is_the_product_of_its_factors() {
        let at = |a: &str| match a {
            "d_crit" => 2.0,
            "k_t" => 3.0,
            "mu" => std::f64::consts::E,
            _ => f64::NAN,
        };
        assert_eq!(Term::parse("d_crit*k_t^2").unwrap().eval(at), 18.0);
        assert_eq!(Term::parse("ln(mu)*d_crit").unwrap().eval(at), 2.0);
        assert!(Term::parse("phi").unwrap().eval(at).is_nan());
    }
}
