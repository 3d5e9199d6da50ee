//! Why a case was refused: [`CaseCheckError`], what is wrong in the text of a case (its
//! TOML, a key, a number out of range, a rule of the case kinds), and [`CaseError`], the
//! same with the case file, or why the file could not be read.

use crate::physics::math::Real;

/// Errors of reading or checking a case, with the file. The inner errors are part of
/// the message, not a `source` (the command line prints the chain with `{:#}`).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CaseError {
    /// The file could not be read.
    #[error("case {file}: cannot read: {message}")]
    Read {
        /// The case file.
        file: String,
        /// The reader's message.
        message: String,
    },
    /// The text is no valid case (names the key).
    #[error("case {file}: {error}")]
    Invalid {
        /// The case file (or the case name).
        file: String,
        /// What is wrong.
        error: CaseCheckError,
    },
}

/// What is wrong in the text of a case ([`super::Case::from_toml`]); names the key.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CaseCheckError {
    /// Not valid TOML.
    #[error("TOML syntax: {0}")]
    Syntax(toml::de::Error),
    /// An unknown key, or a value of the wrong type.
    #[error("key `{path}`: {message}")]
    Key {
        /// Dotted path of the key.
        path: String,
        /// serde's message.
        message: String,
    },
    /// A number that must be finite and > 0.
    #[error("`{key}` = {value} must be finite and > 0")]
    NotPositive {
        /// Dotted key.
        key: String,
        /// Its value.
        value: Real,
    },
    /// A number that must be finite and >= 0.
    #[error("`{key}` = {value} must be finite and >= 0")]
    Negative {
        /// Dotted key.
        key: String,
        /// Its value.
        value: Real,
    },
    /// A case name that cannot be a folder name.
    #[error("case name `{0}` must be letters, digits, `_` or `-`")]
    Name(String),
    /// `steps` that is 0 or no multiple of `output_every`.
    #[error("`steps` = {steps} must be > 0 and a multiple of `output_every` = {output_every}")]
    Steps {
        /// `steps`.
        steps: u64,
        /// `output_every`.
        output_every: u64,
    },
    /// A rule of the case's kind or peer the file breaks, in words.
    #[error("{0}")]
    Rule(&'static str),
    /// A position or velocity component that is not finite.
    #[error("particle[{particle}]: component {component} of position/velocity is not finite")]
    NotFinite {
        /// The particle (0-based).
        particle: usize,
        /// The component: x, y of the position, then of the velocity.
        component: usize,
    },
    /// An orbit of a free particle.
    #[error("particle[{particle}].orbit needs `driven = true`")]
    OrbitNotDriven {
        /// The particle (0-based).
        particle: usize,
    },
    /// An orbit with a centre or turn that is not finite, or no turn.
    #[error("particle[{particle}].orbit: centre and rad_per_step must be finite, rad_per_step != 0")]
    BadOrbit {
        /// The particle (0-based).
        particle: usize,
    },
    /// An orbiting particle with a velocity of its own.
    #[error("particle[{particle}]: an orbiting particle starts with `velocity_m_per_s` = [0, 0]")]
    OrbitVelocity {
        /// The particle (0-based).
        particle: usize,
    },
    /// An orbiting particle on the orbit's centre.
    #[error("particle[{particle}].orbit: the particle sits on the centre")]
    OrbitOnCentre {
        /// The particle (0-based).
        particle: usize,
    },
    /// A comparison without its reason.
    #[error("compare[{compare}].why must say why the tolerance is what it is")]
    NoWhy {
        /// The comparison (0-based).
        compare: usize,
    },
    /// A sample quantity in a case of particles, or the other way round.
    #[error("compare[{compare}]: `{quantity}` is {} sample cases", if *.sampled { "not for" } else { "only for" })]
    SampleQuantity {
        /// The comparison (0-based).
        compare: usize,
        /// The quantity's name.
        quantity: &'static str,
        /// Whether the case is a sample case.
        sampled: bool,
    },
    /// A two-particle quantity in a case of another size.
    #[error("compare[{compare}]: `{quantity}` is defined for two-particle cases only")]
    PairQuantity {
        /// The comparison (0-based).
        compare: usize,
        /// The quantity's name.
        quantity: &'static str,
    },
    /// A comparison that needs more of the case than it has, in words.
    #[error("compare[{compare}]: {rule}")]
    Compare {
        /// The comparison (0-based).
        compare: usize,
        /// What it needs.
        rule: &'static str,
    },
    /// A quantity YADE cases do not have.
    #[error("`{quantity}` is not supported in YADE cases")]
    NotForYade {
        /// The quantity's name.
        quantity: &'static str,
    },
}
