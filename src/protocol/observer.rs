//! What a long phase tells its caller: progress, and whether to stop ([`Observer`]).

/// Receives progress from long phases (the CLI draws a progress bar with it).
pub trait Observer {
    /// A phase starts; `total` is its step budget (an upper bound).
    fn phase_start(&mut self, _name: &str, _total: u64) {}
    /// `done` steps of the phase are done; `message` is a short status.
    fn progress(&mut self, _done: u64, _message: &str) {}
    /// The phase ended.
    fn phase_end(&mut self, _name: &str, _steps: u64) {}
    /// True once the caller wants the run stopped (Ctrl-C in Python): the preparation
    /// stops at its next progress report with [`super::RunError::Interrupted`], the CPU's
    /// compression pauses at its next record (resumable, `done` unset) and the CUDA
    /// backend abandons its segment at its next look at the device. Default: never.
    fn stop_requested(&self) -> bool {
        false
    }
}

/// An observer that ignores everything.
pub struct Quiet;
impl Observer for Quiet {}
