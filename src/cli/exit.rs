//! The exit statuses of `bdem`, in one place. A subcommand that ends without an error
//! returns an [`Ending`]; an error ends the process with 2 (3 if it was the watchdog's),
//! in `main`.
//!
//! | status | meaning |
//! |---|---|
//! | 0 | done |
//! | 1 | a check failed (`bdem validate`), or runs of a study failed (`bdem study run`) |
//! | 2 | bad input (the key, the value and what is allowed) or an I/O error |
//! | 3 | a run became unstable (the watchdog's report names the likely cause) |
//! | 4 | a calibration ended without meeting its targets (`bdem calibrate`) |

/// How a subcommand that did not fail with an error ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Ending {
    /// Done (exit status 0).
    Done,
    /// A check failed, or some of a study's runs failed (1).
    Failed,
    /// The run became unstable (3).
    Unstable,
    /// The calibration's targets were not met (4).
    NotMet,
}

/// Exit status of an error: bad input or I/O.
pub const EXIT_ERROR: u8 = 2;
/// Exit status of an error that was the watchdog's ([`Ending::Unstable`]).
pub const EXIT_UNSTABLE: u8 = 3;

impl Ending {
    /// [`Ending::Done`] for a subcommand that ends with `()` or an error.
    pub fn after<E>(r: Result<(), E>) -> Result<Ending, E> {
        r.map(|()| Ending::Done)
    }

    /// The process's exit status.
    pub fn code(self) -> u8 {
        match self {
            Ending::Done => 0,
            Ending::Failed => 1,
            Ending::Unstable => EXIT_UNSTABLE,
            Ending::NotMet => 4,
        }
    }
}
