//! `bdem._bdem`, the extension module of the Python package `bdem` (python/bdem/): the
//! engine's library, not its command line. Decks are the same TOML with the same keys,
//! units, overrides and validation as `bdem run --set`; a run is the same protocol
//! (docs/model.md §7) on the same engine, so its curve, breaks and summary are the bytes
//! `bdem run` writes. The GIL is released while a run computes; Ctrl-C stops it at the
//! preparation's next progress report, the compression's next record on the CPU, or the
//! device's next look at its samples on CUDA (the Python side raises `KeyboardInterrupt`,
//! nothing written).
//!
//! Studies (`study.rs`: `study`, `study_status`) and the cross-code validation
//! (`validate.rs`: `validate`) call the library's drivers (`bdem::study::driver`,
//! `bdem::validate::driver`), which the command line calls too.
//!
//! The Python side (bdem/__init__.py) turns the texts returned here into numpy arrays and
//! dicts; the CSV and JSON writers stay the engine's own (src/output/csv.rs), so there is
//! one writer of each file. The library's messages name the command line's options; the
//! exceptions raised here name the Python arguments instead (`words.rs`). The exception
//! classes belong to the module `bdem` (`bdem.DeckError`, ...), where users import them.

use bdem::backend::{self, BackendChoice};
use bdem::deck::presets::{preset, PRESETS};
use bdem::deck::Deck;
use bdem::output::run_dir::run_files;
use bdem::protocol::{Observer, RunError, RunOptions, RunResult};
use bdem::run::{run_to_folder, RunFailure, RunPlan};
use pyo3::create_exception;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyString};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

mod study;
mod validate;
mod words;

use words::python_words;

create_exception!(
    bdem,
    DeckError,
    PyValueError,
    "A deck was refused: the message names the key, the value and what is allowed."
);
create_exception!(
    bdem,
    InstabilityError,
    PyRuntimeError,
    "The watchdog stopped a run: the message says what was detected and its likely cause."
);
create_exception!(
    bdem,
    BackendError,
    PyRuntimeError,
    "The backend asked for cannot run (no CUDA device, an option it lacks)."
);
create_exception!(bdem, RunFailed, PyRuntimeError, "A run failed for another reason (packing, a file not written).");

fn deck_error(e: impl std::fmt::Display) -> PyErr {
    DeckError::new_err(python_words(&e.to_string()))
}

/// A deck: the TOML text it came from, the overrides applied in order, and the resolved,
/// validated deck. Every change re-resolves from the text, so a refused `set` leaves the
/// deck as it was.
#[pyclass(name = "Deck", module = "bdem")]
#[derive(Clone)]
struct PyDeck {
    text: String,
    overrides: Vec<String>,
    origin: String,
    deck: Deck,
}

impl PyDeck {
    fn new(text: String, origin: String) -> PyResult<PyDeck> {
        let deck = Deck::from_toml_with_overrides(&text, &[])
            .map_err(|e| deck_error(format!("deck {origin} refused: {e}")))?;
        Ok(PyDeck { text, overrides: Vec::new(), origin, deck })
    }
}

/// The `--set` text of a Python value: booleans and numbers as TOML writes them (a float
/// by Python's `repr`, the shortest text that reads back to the same double), strings as
/// given (like the command line: `damping.model=local`).
fn override_value(value: &Bound<'_, PyAny>) -> PyResult<String> {
    if value.is_instance_of::<PyBool>() {
        return Ok(if value.extract::<bool>()? { "true".into() } else { "false".into() });
    }
    if value.is_instance_of::<PyInt>() || value.is_instance_of::<PyFloat>() {
        let r = value.repr()?.to_string();
        return Ok(match r.as_str() {
            "inf" => "inf".into(),
            "-inf" => "-inf".into(),
            "nan" => "nan".into(),
            _ => r,
        });
    }
    if value.is_instance_of::<PyString>() {
        return value.extract::<String>();
    }
    Err(DeckError::new_err(format!(
        "a deck value is a number, true/false or a string, not {}",
        value.get_type().name()?
    )))
}

fn toml_to_py(py: Python<'_>, v: &toml::Value) -> PyResult<PyObject> {
    Ok(match v {
        toml::Value::String(s) => s.into_pyobject(py)?.into_any().unbind(),
        toml::Value::Integer(i) => i.into_pyobject(py)?.into_any().unbind(),
        toml::Value::Float(f) => f.into_pyobject(py)?.into_any().unbind(),
        toml::Value::Boolean(b) => b.into_pyobject(py)?.to_owned().into_any().unbind(),
        toml::Value::Datetime(d) => d.to_string().into_pyobject(py)?.into_any().unbind(),
        toml::Value::Array(a) => {
            let items: Vec<PyObject> = a.iter().map(|x| toml_to_py(py, x)).collect::<PyResult<_>>()?;
            items.into_pyobject(py)?.into_any().unbind()
        }
        toml::Value::Table(t) => {
            let d = PyDict::new(py);
            for (k, x) in t {
                d.set_item(k, toml_to_py(py, x)?)?;
            }
            d.into_any().unbind()
        }
    })
}

#[pymethods]
impl PyDeck {
    /// An embedded preset by name (`paper`, `small`; `bdem.presets()` lists them).
    #[staticmethod]
    fn preset(name: &str) -> PyResult<PyDeck> {
        let text = preset(name).ok_or_else(|| {
            deck_error(format!(
                "unknown preset `{name}`; known: {}",
                PRESETS.iter().map(|p| p.0).collect::<Vec<_>>().join(", ")
            ))
        })?;
        PyDeck::new(text.to_string(), format!("preset:{name}"))
    }

    /// A deck file (TOML, `version = 1`).
    #[staticmethod]
    fn from_toml(path: PathBuf) -> PyResult<PyDeck> {
        let text = std::fs::read_to_string(&path)
            .map_err(|e| DeckError::new_err(format!("cannot read deck {}: {e}", path.display())))?;
        PyDeck::new(text, path.display().to_string())
    }

    /// A deck from its TOML text.
    #[staticmethod]
    fn from_str(text: &str) -> PyResult<PyDeck> {
        PyDeck::new(text.to_string(), "(text)".into())
    }

    /// Sets a key, as `--set key=value` does (same keys, units and validation): raises
    /// `bdem.DeckError` naming the key, the value and the allowed range, and then leaves
    /// the deck unchanged. Returns the deck, so calls chain.
    fn set<'py>(mut slf: PyRefMut<'py, Self>, key: &str, value: &Bound<'py, PyAny>) -> PyResult<PyRefMut<'py, Self>> {
        let spec = format!("{key}={}", override_value(value)?);
        let mut overrides = slf.overrides.clone();
        overrides.push(spec);
        let deck = Deck::from_toml_with_overrides(&slf.text, &overrides).map_err(|e| match e {
            // A malformed override in the call's words (`--set` is the command line's).
            bdem::deck::DeckError::Override { message, .. } => {
                match (PyString::new(value.py(), key).repr(), value.repr()) {
                    (Ok(k), Ok(v)) => deck_error(format!("deck {} refused: set({k}, {v}): {message}", slf.origin)),
                    (Err(e), _) | (_, Err(e)) => e,
                }
            }
            e => deck_error(format!("deck {} refused: {e}", slf.origin)),
        })?;
        slf.overrides = overrides;
        slf.deck = deck;
        Ok(slf)
    }

    /// The value of a dotted key of the resolved deck (`deck.get("contact.mu")`), or a
    /// whole section as a dict; `KeyError` for a key the deck has not.
    fn get(&self, py: Python<'_>, key: &str) -> PyResult<PyObject> {
        let root: toml::Value = toml::from_str(&self.deck.to_toml()).expect("a deck's TOML reads back");
        let mut node = &root;
        for part in key.split('.') {
            node = node.get(part).ok_or_else(|| pyo3::exceptions::PyKeyError::new_err(key.to_string()))?;
        }
        toml_to_py(py, node)
    }

    /// The resolved deck as TOML (what `bdem check` prints and `deck.toml` holds).
    fn to_toml(&self) -> String {
        self.deck.to_toml()
    }

    /// sha256 of the resolved deck (hex), the `deck_hash` of summaries and studies.
    fn hash(&self) -> String {
        self.deck.hash()
    }

    /// The time step against its bound (docs/model.md §4) and the step estimate, as
    /// `bdem check` prints them: `dt_s`, `bound_s`, `fraction_of_bound`, `stable`,
    /// `bound` (the bound's derivation), `settle_max`, `relax_max`, `compression` (steps),
    /// `h0_m` (m), `particle_steps`.
    fn check<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        let b = self.deck.time_step_bound();
        let dt = self.deck.time_step();
        d.set_item("dt_s", dt)?;
        d.set_item("bound_s", b.tau_max_s)?;
        d.set_item("fraction_of_bound", dt / b.tau_max_s)?;
        d.set_item("stable", dt <= b.tau_max_s)?;
        d.set_item("bound", b.explain())?;
        let e = self.deck.step_estimate();
        d.set_item("settle_max", e.settle_max)?;
        d.set_item("relax_max", e.relax_max)?;
        d.set_item("compression", e.compression)?;
        d.set_item("h0_m", e.h0_m)?;
        d.set_item("particle_steps", e.particle_steps)?;
        Ok(d)
    }

    /// The overrides applied, in order (`key=value`, as `--set` takes them).
    #[getter]
    fn overrides(&self) -> Vec<String> {
        self.overrides.clone()
    }

    /// Where the deck came from (`preset:NAME`, a path, `(text)`).
    #[getter]
    fn origin(&self) -> String {
        self.origin.clone()
    }

    fn copy(&self) -> PyDeck {
        self.clone()
    }

    fn __repr__(&self) -> String {
        let set: Vec<String> = self.overrides.iter().map(|o| format!(" --set {o}")).collect();
        format!("<bdem.Deck {}{} hash {}>", self.origin, set.join(""), &self.deck.hash()[..12])
    }
}

/// The embedded presets: (name, description).
#[pyfunction]
fn presets() -> Vec<(String, String)> {
    PRESETS.iter().map(|p| (p.0.to_string(), p.1.to_string())).collect()
}

/// Reports the phases to a Python callable `progress(phase, done, total, message)`, at
/// most every 0.1 s (from the thread that runs the compression, taking the GIL for the
/// call). A callback that raises stops the run like Ctrl-C: its exception is kept in
/// `raised` and `stop` is set, so the compression pauses at its next record.
struct PyObserver<'a> {
    callback: Option<PyObject>,
    phase: String,
    total: u64,
    last: Instant,
    raised: Option<PyErr>,
    stop: &'a AtomicBool,
}

impl PyObserver<'_> {
    fn poll(&mut self, done: u64, message: &str, force: bool) {
        let Some(cb) = &self.callback else { return };
        if self.raised.is_some() || (!force && self.last.elapsed() < Duration::from_millis(100)) {
            return;
        }
        self.last = Instant::now();
        if let Err(e) = Python::with_gil(|py| cb.call1(py, (self.phase.as_str(), done, self.total, message))) {
            self.raised = Some(e);
            self.stop.store(true, Ordering::Relaxed);
        }
    }
}

impl Observer for PyObserver<'_> {
    fn phase_start(&mut self, name: &str, total: u64) {
        self.phase = name.to_string();
        self.total = total;
        self.poll(0, "", true);
    }
    fn progress(&mut self, done: u64, message: &str) {
        self.poll(done, message, false);
    }
    fn phase_end(&mut self, _name: &str, steps: u64) {
        self.total = steps;
        self.poll(steps, "", true);
    }
    fn stop_requested(&self) -> bool {
        self.stop.load(Ordering::Relaxed)
    }
}

/// How a run ended, before the Python exceptions are made (they need the GIL).
enum Outcome {
    Done(Box<RunResult>),
    Interrupted(PyErr),
    Unstable(String),
    Backend(String),
    Failed(String),
}

/// The backend named by a `backend=` argument: "auto", "cpu" or "cuda".
pub(crate) fn choice(name: &str) -> PyResult<BackendChoice> {
    match name {
        "cpu" => Ok(BackendChoice::Cpu),
        "cuda" => Ok(BackendChoice::Cuda),
        "auto" => Ok(BackendChoice::Auto),
        _ => Err(BackendError::new_err(format!("backend = {name:?}: allowed \"auto\", \"cpu\" or \"cuda\""))),
    }
}

/// Runs `work` on a thread of its own while this (the calling, usually the main) thread
/// waits with the GIL released and looks for signals every 50 ms (Python delivers Ctrl-C
/// to the main thread only): at the first one `stop` is set, for `work` to see, and the
/// signal's exception is kept. Returns what `work` returned (None if it panicked) and that
/// exception.
pub(crate) fn watching_signals<R: Send>(
    py: Python<'_>,
    stop: &AtomicBool,
    work: impl FnOnce() -> R + Send,
) -> (Option<R>, Option<PyErr>) {
    let mut interrupt: Option<PyErr> = None;
    let joined = std::thread::scope(|s| {
        let worker = s.spawn(work);
        loop {
            py.allow_threads(|| std::thread::sleep(Duration::from_millis(50)));
            if worker.is_finished() {
                break;
            }
            if interrupt.is_none() {
                if let Err(e) = py.check_signals() {
                    interrupt = Some(e);
                    stop.store(true, Ordering::Relaxed);
                }
            }
        }
        worker.join().ok()
    });
    (joined, interrupt)
}

/// Runs `deck` (protocol steps 1-5) and returns `(stress_strain.csv, breaks.csv,
/// summary.json)` as text, the bytes `bdem run` writes; with `out`, writes the run folder
/// as `bdem run --out` does. `backend`: "auto", "cpu" or "cuda"; `threads`: the CPU's
/// (default: all cores); `progress`: a callable `(phase, done, total, message)` or None.
#[pyfunction]
#[pyo3(signature = (deck, out=None, backend="auto", threads=None, progress=None, allow_unstable_dt=false))]
fn run(
    py: Python<'_>,
    deck: &PyDeck,
    out: Option<PathBuf>,
    backend: &str,
    threads: Option<usize>,
    progress: Option<PyObject>,
    allow_unstable_dt: bool,
) -> PyResult<Vec<(String, String)>> {
    let choice = choice(backend)?;
    if threads == Some(0) {
        return Err(PyValueError::new_err("threads = 0: allowed an integer >= 1, or None for all cores"));
    }
    deck.deck.check_time_step(allow_unstable_dt).map_err(deck_error)?;
    let d = deck.deck.clone();
    let stop = AtomicBool::new(false);
    let (joined, interrupt) = watching_signals(py, &stop, || {
        let mut obs = PyObserver {
            callback: progress,
            phase: String::new(),
            total: 0,
            last: Instant::now(),
            raised: None,
            stop: &stop,
        };
        let outcome = run_on_backend(&d, choice, threads, &mut obs, out.as_deref());
        (outcome, obs.raised.take())
    });
    let (outcome, raised) = joined
        .unwrap_or_else(|| (Outcome::Failed("the run panicked (a bug: please report it with the deck)".into()), None));
    let outcome = match interrupt.or(raised) {
        Some(e) => Outcome::Interrupted(e),
        None => outcome,
    };
    match outcome {
        // The run folder's files as `bdem run` writes them (`output::run_dir::run_files`).
        Outcome::Done(r) => Ok(run_files(&r)
            .into_iter()
            .map(|(name, bytes)| (name, String::from_utf8(bytes).expect("bdem's run files are UTF-8")))
            .collect()),
        Outcome::Interrupted(e) => Err(e),
        Outcome::Unstable(m) => Err(InstabilityError::new_err(python_words(&m))),
        Outcome::Backend(m) => Err(BackendError::new_err(python_words(&m))),
        Outcome::Failed(m) => Err(RunFailed::new_err(python_words(&m))),
    }
}

/// The backend resolved for the deck, a rayon pool of `threads` (None: all cores), and the
/// run in it ([`run_resolved`]).
fn run_on_backend(
    d: &Deck,
    choice: BackendChoice,
    threads: Option<usize>,
    obs: &mut PyObserver,
    out: Option<&std::path::Path>,
) -> Outcome {
    // The one choice of backend::select, with the CLI's rules and messages (`auto` falls
    // back to the CPU; the note is not printed here: `summary.backend` says what ran).
    let selected = match backend::select(backend::Requested::Backend(choice), None).and_then(|s| s.for_deck(d)) {
        Ok(s) => s,
        Err(e) => return Outcome::Backend(e.to_string()),
    };
    let pool = match rayon::ThreadPoolBuilder::new().num_threads(threads.unwrap_or(0)).build() {
        Ok(p) => p,
        Err(e) => return Outcome::Failed(format!("cannot start {threads:?} threads: {e}")),
    };
    pool.install(|| run_resolved(d, &selected, obs, out))
}

/// The run on the resolved backend, in the current rayon pool: preparation, then the
/// compression through the CLI's own run sequence ([`bdem::run::run_to_folder`]) on the
/// backend's engine, writing `out` at the end (nothing when stopped before; a run the
/// watchdog stops leaves its partial curve and, on the CPU, `last_good_checkpoint.bin`).
fn run_resolved(
    d: &Deck,
    selected: &backend::Selected,
    obs: &mut PyObserver,
    out: Option<&std::path::Path>,
) -> Outcome {
    let opts = RunOptions { allow_unstable_dt: true };
    let plan = RunPlan { out: out.map(|o| o.to_path_buf()), checkpoint_every: 0, vtk_every: 0, resumed: false };
    match run_to_folder(d, None, &opts, &plan, &*selected.engine(), obs) {
        Ok(result) => Outcome::Done(Box::new(result)),
        Err(RunFailure::Unstable { message }) => Outcome::Unstable(message),
        Err(RunFailure::Run(RunError::Interrupted { .. })) => Outcome::Failed("interrupted".into()),
        Err(e @ RunFailure::Run(RunError::Gpu(_))) => Outcome::Backend(e.to_string()),
        Err(e) => Outcome::Failed(e.to_string()),
    }
}

/// The extension module.
#[pymodule]
fn _bdem(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyDeck>()?;
    m.add_function(wrap_pyfunction!(presets, m)?)?;
    m.add_function(wrap_pyfunction!(run, m)?)?;
    m.add("DeckError", m.py().get_type::<DeckError>())?;
    m.add("InstabilityError", m.py().get_type::<InstabilityError>())?;
    m.add("BackendError", m.py().get_type::<BackendError>())?;
    m.add("RunFailed", m.py().get_type::<RunFailed>())?;
    study::register(m)?;
    validate::register(m)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
