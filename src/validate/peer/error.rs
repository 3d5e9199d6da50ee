//! Why a peer's output could not be read: one error type for the parsers of every peer
//! (YADE's output files, LIGGGHTS' dump and log). Each names the line (1-based) where it
//! can, and what was found there.

/// Why a peer's output file could not be parsed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PeerParseError {
    /// The file has no final `end` line: the peer's script stopped before it finished.
    #[error("no `end` line: the script did not finish")]
    Unfinished,
    /// A row that is none of the rows the file may hold.
    #[error("line {line}: cannot read `{text}`")]
    Unreadable {
        /// The line (1-based).
        line: usize,
        /// The line as written.
        text: String,
    },
    /// A row with the wrong number of columns.
    #[error("line {line}: {found} columns, expected {expected}")]
    Columns {
        /// The line (1-based).
        line: usize,
        /// Columns found.
        found: usize,
        /// Columns a row has.
        expected: usize,
    },
    /// A step that is no integer.
    #[error("line {line}: bad step `{text}`")]
    BadStep {
        /// The line (1-based).
        line: usize,
        /// The field as written.
        text: String,
    },
    /// A value that is no number.
    #[error("line {line}: bad number `{text}`")]
    BadNumber {
        /// The line (1-based).
        line: usize,
        /// The field as written.
        text: String,
    },
    /// A dump frame that does not start with `ITEM: TIMESTEP`.
    #[error("line {line}: expected `ITEM: TIMESTEP`, found `{text}`")]
    NoTimestep {
        /// The line (1-based).
        line: usize,
        /// The line as written.
        text: String,
    },
    /// A dump frame's header line that is not the one due there.
    #[error("line {line}: expected `{item}`")]
    NoItem {
        /// The line (1-based).
        line: usize,
        /// The header expected, e.g. `ITEM: NUMBER OF ATOMS`.
        item: &'static str,
    },
    /// The dump ends inside a frame.
    #[error("dump ends inside a frame (expected {expected})")]
    DumpEnds {
        /// What the next line should have been.
        expected: &'static str,
    },
    /// A dump frame's atom count that is no integer.
    #[error("line {line}: bad atom count `{text}`")]
    BadAtomCount {
        /// The line (1-based).
        line: usize,
        /// The line as written.
        text: String,
    },
    /// A dump frame with another number of atoms than the case.
    #[error("line {line}: {found} atoms, the case has {expected}")]
    AtomCount {
        /// The line (1-based).
        line: usize,
        /// Atoms in the frame.
        found: usize,
        /// Particles of the case.
        expected: usize,
    },
    /// The dump lacks a column bdem reads.
    #[error("dump has no column `{name}`")]
    NoColumn {
        /// The column, e.g. `vx`.
        name: &'static str,
    },
    /// An atom row with fewer columns than its header.
    #[error("line {line}: short row")]
    ShortRow {
        /// The line (1-based).
        line: usize,
    },
    /// An atom row with a field that is no number.
    #[error("line {line}: bad number in `{text}`")]
    BadRow {
        /// The line (1-based).
        line: usize,
        /// The row as written.
        text: String,
    },
    /// An atom id outside 1..=n, or given twice in a frame.
    #[error("line {line}: atom id {id} out of range or repeated")]
    AtomId {
        /// The line (1-based).
        line: usize,
        /// The id as read.
        id: usize,
    },
    /// A thermo row of the log with the wrong number of columns.
    #[error("log line {line}: {found} columns, expected {expected}: `{text}`")]
    LogColumns {
        /// The log line (1-based).
        line: usize,
        /// Columns found.
        found: usize,
        /// Columns a row has.
        expected: usize,
        /// The row as written (trimmed).
        text: String,
    },
    /// A thermo row of the log whose step is no integer.
    #[error("log line {line}: bad step `{text}`")]
    LogBadStep {
        /// The log line (1-based).
        line: usize,
        /// The field as written.
        text: String,
    },
    /// A thermo row of the log with a value that is no number.
    #[error("log line {line}: bad number `{text}`")]
    LogBadNumber {
        /// The log line (1-based).
        line: usize,
        /// The field as written.
        text: String,
    },
    /// The log has no thermo block.
    #[error("no thermo rows in the log")]
    NoThermoRows,
}
