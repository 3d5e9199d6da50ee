//! Why a regression could not be fitted: a term that does not parse, too few
//! observations, collinear terms, or a failed solve. Each message starts with the
//! response (or names the term), as `regression.json` and the report store it.

use super::terms::{TermError, TERM_GRAMMAR};

/// Why a model could not be fitted ([`super::ols()`], [`super::fit_terms`]).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RegressionError {
    /// A term of the model does not parse.
    #[error("term `{term}`: {error}; a term is {TERM_GRAMMAR}")]
    Term {
        /// The term as written.
        term: String,
        /// What is wrong with it (in the message, not a `source`).
        error: TermError,
    },
    /// No more observations than coefficients.
    #[error("{response}: {observations} observations cannot fit {coefficients} coefficients (need more than {coefficients})")]
    TooFewObservations {
        /// The response fitted.
        response: String,
        /// Observations.
        observations: usize,
        /// Coefficients, the intercept included.
        coefficients: usize,
    },
    /// The design matrix is rank-deficient.
    #[error("{response}: the terms {} are collinear in this data", .terms.join(", "))]
    Collinear {
        /// The response fitted.
        response: String,
        /// The terms of the model (without the intercept).
        terms: Vec<String>,
    },
    /// The least-squares solve failed.
    #[error("{response}: {message}")]
    Solve {
        /// The response fitted.
        response: String,
        /// The solver's message.
        message: &'static str,
    },
}
