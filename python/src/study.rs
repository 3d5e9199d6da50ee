//! `bdem._bdem.study` and `bdem._bdem.study_status`: a study run or resumed, and its
//! status, through the library's study driver (`bdem::study::driver`, what `bdem study
//! run` and `bdem study status` call), so the study folder is the same to the byte
//! (`wall_s` aside) as the command line's.
//!
//! The study runs on a thread of its own while the calling thread waits with the GIL
//! released and looks for signals every 50 ms (as `run` does): on Ctrl-C no run is
//! started any more, the runs under way finish and are stored, and `KeyboardInterrupt` is
//! raised; the folder is then resumable (by `bdem.study(out=...)` or `bdem study run
//! --out`).

use crate::words::python_words;
use crate::{BackendError, RunFailed};
use bdem::study::driver::{self, DriverError, Event, RunOptions, SpecChoice, StudyStatus};
use bdem::study::spec::{Shard, StudyError as SpecError};
use pyo3::create_exception;
use pyo3::exceptions::{PyFileNotFoundError, PyOSError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Mutex;

create_exception!(
    bdem,
    StudyError,
    PyValueError,
    "A study or a study option was refused: the message names the key or option, the value and what is allowed."
);

/// The Python exception of a driver error: `StudyError` for a refused study or option,
/// `FileNotFoundError` for a folder that is no study folder, `OSError` for other files,
/// `BackendError`, `RunFailed` for runs not stored or tables not built.
fn py_err(e: DriverError) -> PyErr {
    let msg = match &e {
        DriverError::Study(s) => spec_message(s),
        e => python_words(&chain(e)),
    };
    match e {
        DriverError::Study(SpecError::Io(bdem::io_error::IoError { path, .. })) => {
            if std::path::Path::new(&path).exists() {
                PyOSError::new_err(msg)
            } else {
                PyFileNotFoundError::new_err(msg)
            }
        }
        DriverError::Study(_) | DriverError::Option { .. } => StudyError::new_err(msg),
        DriverError::Backend(_) => BackendError::new_err(msg),
        DriverError::NotStored(_) | DriverError::Report(_) => RunFailed::new_err(msg),
    }
}

/// A refused study or study option as one line, in Python's words: an option as the
/// argument of `bdem.study` that gave it ([`crate::words::study_option`]), anything else
/// as the command line says it, its options put as arguments ([`python_words`]).
fn spec_message(e: &SpecError) -> String {
    match e {
        SpecError::File(f) => crate::words::study_option(f).unwrap_or_else(|| python_words(&chain(e))),
        e => python_words(&chain(e)),
    }
}

/// The error and its sources as one line, as the command line prints an error
/// ([`bdem::cli::error_chain::one_line`]: a cause the message already says is not repeated),
/// so a refusal reads the same from Python.
pub(crate) fn chain(e: &(dyn std::error::Error + 'static)) -> String {
    bdem::cli::error_chain::one_line(std::iter::successors(Some(e), |e| e.source()))
}

/// Runs or resumes a study (the loop of `bdem study run`), returning what was done as a
/// dict. `progress`: a callable `(event, text, ended, of)` called as the study goes
/// (`event` one of "fallback", "plan", "run", "segment", "finished"; `text` the line
/// `bdem study run` prints for it, without the `[k/n]` of a run; `ended`, `of`: runs of
/// this session ended and planned), or None.
#[pyfunction]
#[pyo3(signature = (study=None, out=None, realizations=None, subset=Vec::new(), particles=None, set=Vec::new(),
                    backend="auto", threads=None, gpus=None, shard=None, retry_failed=false, progress=None))]
#[allow(clippy::too_many_arguments)]
pub fn study<'py>(
    py: Python<'py>,
    study: Option<String>,
    out: Option<PathBuf>,
    realizations: Option<u32>,
    subset: Vec<String>,
    particles: Option<usize>,
    set: Vec<String>,
    backend: &str,
    threads: Option<usize>,
    gpus: Option<String>,
    shard: Option<String>,
    retry_failed: bool,
    progress: Option<PyObject>,
) -> PyResult<Bound<'py, PyDict>> {
    let choice = crate::choice(backend)?;
    if threads == Some(0) {
        return Err(StudyError::new_err("threads = 0 is out of range: allowed an integer >= 1, or None for all cores"));
    }
    let shard = shard.as_deref().map(Shard::parse).transpose().map_err(|e| StudyError::new_err(spec_message(&e)))?;
    let spec = SpecChoice { study, realizations, subset, particles, set };
    let stop = AtomicBool::new(false);
    let opts = RunOptions { shard, backend: choice, threads, gpus, retry_failed, stop: Some(&stop) };
    let raised: Mutex<Option<PyErr>> = Mutex::new(None);
    let on_event = |e: Event<'_>| {
        let Some(cb) = &progress else { return };
        let (kind, text, ended, of) = match e {
            Event::Fallback(note) => ("fallback", python_words(note), 0, 0),
            Event::Plan(p) => ("plan", python_words(&p.to_string()), 0, p.to_run),
            Event::Run(r) => ("run", r.to_string(), r.ended, r.of),
            Event::Segment(t) => ("segment", driver::segment_line(t), 0, 0),
            Event::Finished { done, failed, wall_s } => {
                ("finished", format!("{done} runs done, {failed} failed in {wall_s:.1} s"), done + failed, 0)
            }
        };
        let mut r = raised.lock().expect("lock");
        if r.is_some() {
            return;
        }
        if let Err(err) = Python::with_gil(|py| cb.call1(py, (kind, text, ended, of))) {
            *r = Some(err);
            stop.store(true, Ordering::Relaxed);
        }
    };
    let (result, interrupt) =
        crate::watching_signals(py, &stop, || driver::run(&spec, out.as_deref(), &opts, &on_event));
    let Some(outcome) = result else {
        return Err(RunFailed::new_err("the study panicked (a bug: please report it with the study)"));
    };
    if let Some(e) = interrupt.or(raised.into_inner().expect("lock")) {
        return Err(e);
    }
    let o = outcome.map_err(py_err)?;
    let d = PyDict::new(py);
    d.set_item("name", &o.plan.name)?;
    d.set_item("dir", &o.plan.dir)?;
    d.set_item("runs", o.plan.runs)?;
    d.set_item("shard", o.plan.shard.map(|(s, _)| s.to_string()))?;
    d.set_item("shard_runs", o.plan.shard.map(|(_, n)| n))?;
    d.set_item("done_before", o.plan.done_before)?;
    d.set_item("failed_kept", o.plan.failed_kept)?;
    d.set_item("to_run", o.plan.to_run)?;
    d.set_item("runs_done", o.runs_done)?;
    d.set_item("runs_failed", o.runs_failed)?;
    d.set_item("failed_total", o.failed_total())?;
    d.set_item("wall_s", o.wall_s)?;
    d.set_item("backend", o.plan.backend)?;
    d.set_item("device", &o.plan.device)?;
    d.set_item("stopped", o.stopped)?;
    match &o.built {
        Some(b) => {
            d.set_item("complete", b.status.done)?;
            d.set_item("results", o.store.dir.join("results.csv"))?;
            d.set_item("report", &b.report)?;
            d.set_item("figures", b.figures.iter().flat_map(|f| f.files.clone()).collect::<Vec<_>>())?;
        }
        None => {
            d.set_item("complete", o.plan.done_before + o.runs_done)?;
            d.set_item("results", py.None())?;
            d.set_item("report", py.None())?;
            d.set_item("figures", Vec::<PathBuf>::new())?;
        }
    }
    Ok(d)
}

fn status_dict<'py>(py: Python<'py>, st: &StudyStatus) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("name", &st.name)?;
    d.set_item("dir", &st.dir)?;
    d.set_item("shard", st.shard.map(|s| s.to_string()))?;
    d.set_item("total", st.total)?;
    d.set_item("done", st.done)?;
    d.set_item("percent_done", st.percent_done())?;
    let failed: Vec<Bound<'py, PyDict>> = st
        .failed
        .iter()
        .map(|f| {
            let x = PyDict::new(py);
            x.set_item("id", &f.id)?;
            x.set_item("error", &f.error)?;
            x.set_item("wall_s", f.wall_s)?;
            x.set_item("backend", &f.backend)?;
            Ok(x)
        })
        .collect::<PyResult<_>>()?;
    d.set_item("failed", failed)?;
    d.set_item("pending", st.pending.iter().map(|p| p.id.clone()).collect::<Vec<_>>())?;
    let ck = PyDict::new(py);
    for p in &st.pending {
        if let Some(c) = p.checkpoint {
            let x = PyDict::new(py);
            x.set_item("compression_step", c.compression_step)?;
            x.set_item("eps_yy", c.eps_yy)?;
            ck.set_item(&p.id, x)?;
        }
    }
    d.set_item("checkpoints", ck)?;
    d.set_item("run_wall_s", st.run_wall_s)?;
    let vl = PyDict::new(py);
    for (id, eps) in &st.validity_limited {
        vl.set_item(id, eps)?;
    }
    d.set_item("validity_limited", vl)?;
    let sessions: Vec<Bound<'py, PyDict>> = st
        .sessions
        .iter()
        .map(|s| {
            let x = PyDict::new(py);
            x.set_item("id", &s.id)?;
            x.set_item("started_unix_s", s.started_unix_s)?;
            x.set_item("wall_s", s.wall_s)?;
            x.set_item("backend", &s.backend)?;
            x.set_item("device", &s.device)?;
            x.set_item("host", &s.host)?;
            x.set_item("shard", s.shard.map(|s| s.to_string()))?;
            x.set_item("runs_planned", s.runs_planned)?;
            x.set_item("runs_done", s.runs_done)?;
            x.set_item("runs_failed", s.runs_failed)?;
            Ok(x)
        })
        .collect::<PyResult<_>>()?;
    d.set_item("sessions", sessions)?;
    Ok(d)
}

/// The status of a study folder (`bdem study status`) as a dict; `shard` ("I/N") for one
/// shard's runs only.
#[pyfunction]
#[pyo3(signature = (out, shard=None))]
pub fn study_status<'py>(py: Python<'py>, out: PathBuf, shard: Option<String>) -> PyResult<Bound<'py, PyDict>> {
    let shard = shard.as_deref().map(Shard::parse).transpose().map_err(|e| StudyError::new_err(spec_message(&e)))?;
    let st = py.allow_threads(|| driver::status(&out, shard)).map_err(py_err)?;
    status_dict(py, &st)
}

/// Registers the study functions and `StudyError` on the extension module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(study, m)?)?;
    m.add_function(wrap_pyfunction!(study_status, m)?)?;
    m.add("StudyError", m.py().get_type::<StudyError>())?;
    Ok(())
}
