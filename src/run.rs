//! One compression run to its run folder, as `bdem run` (and `bdem.run` in Python) does
//! it, on any engine ([`crate::protocol::loading::engine::LoadingEngine`]: the CPU's or a CUDA
//! device's): the compression advanced segment by segment ([`compress_to_folder`]), with a
//! checkpoint (`checkpoint.bin`, written atomically) at least every `checkpoint_every`
//! compression steps and a ParaView frame at least every `vtk_every` between segments;
//! then `stress_strain.csv`, `breaks.csv` and `summary.json`
//! (`output::run_dir::write_run`), and the checkpoint removed. The segments fall at
//! records and change no result (tests/run_segments.rs): a run checkpointed, killed and
//! resumed, on the CPU or on CUDA, writes the bytes of one that never stopped.
//!
//! A run that the watchdog stops ([`crate::physics::watchdog`]) loses nothing it had: the curve up to
//! the last good record is written to the folder (`summary.json` says `stopped_by`), and on
//! the CPU the last good state is kept in `last_good_checkpoint.bin`, which `--resume`
//! takes once copied to `checkpoint.bin`.

use crate::checkpoint;
use crate::deck::Deck;
use crate::output::run_dir::write_run;
use crate::output::run_dir::OutputError;
use crate::output::vtk::VtkSeries;
use crate::physics::watchdog::Instability;
use crate::protocol::loading::engine::{LoadingEngine, Until};
use crate::protocol::{LoadingPhase, Observer, RunError, RunOptions, RunResult};
use std::path::{Path, PathBuf};

/// The file that keeps the last good state of a run the watchdog stopped on the CPU.
pub const LAST_GOOD_FILE_NAME: &str = "last_good_checkpoint.bin";

/// How to run and where to write; `checkpoint_every` and `vtk_every` count compression
/// steps (0: none).
#[derive(Clone, Debug)]
pub struct RunPlan {
    /// The run folder (created; every file in it written atomically). None: nothing is
    /// written (the Python package's run without `out`); checkpoints and frames then
    /// cannot be asked for.
    pub out: Option<PathBuf>,
    /// Write `out/checkpoint.bin` at the start of compression, then at the first record at
    /// least this many compression steps after the last one (0: never).
    pub checkpoint_every: u64,
    /// Write a VTK frame (`out/vtk/frame_STEP.vtu`, listed in `out/vtk/series.pvd`) at the
    /// start of compression (not again on resume), at the first record at least this many
    /// compression steps after the last one, and at the end (0: never).
    pub vtk_every: u64,
    /// Whether the compression was read from `out/checkpoint.bin` (the checkpoint is then
    /// removed at the end even when `checkpoint_every` is 0).
    pub resumed: bool,
}

/// Why a run did not write its full result.
#[derive(Debug, thiserror::Error)]
pub enum RunFailure {
    /// Checkpoints or frames asked for without a run folder to keep them.
    #[error("{option} needs a run folder to write into (out)")]
    NoFolder {
        /// The option ("checkpoint_every", "vtk_every", "resumed").
        option: &'static str,
    },
    /// The watchdog stopped the run; the message says what was detected and what was
    /// saved (the partial curve, the last good state).
    #[error("{message}")]
    Unstable {
        /// What was detected and where the saved state and curve are.
        message: String,
    },
    /// The engine handed the compression back unfinished without advancing it (a bug of
    /// the engine; the run would never end).
    #[error("the {engine} engine made no progress at compression step {step}")]
    Stalled {
        /// The engine's name.
        engine: String,
        /// The compression step it stayed at.
        step: u64,
    },
    /// Any other failure of the run (deck, engine, device, a checkpoint not written, an
    /// interruption).
    #[error(transparent)]
    Run(#[from] RunError),
    /// The run folder could not be written.
    #[error(transparent)]
    Output(#[from] OutputError),
}

/// Refuses, before anything runs, checkpoints, frames or a resume without a run folder.
pub fn check_plan(plan: &RunPlan) -> Result<(), RunFailure> {
    if plan.out.is_some() {
        return Ok(());
    }
    for (option, set) in
        [("checkpoint_every", plan.checkpoint_every > 0), ("vtk_every", plan.vtk_every > 0), ("resumed", plan.resumed)]
    {
        if set {
            return Err(RunFailure::NoFolder { option });
        }
    }
    Ok(())
}

fn io_at(path: &Path) -> impl FnOnce(std::io::Error) -> RunError + '_ {
    move |source| RunError::Checkpoint { path: path.display().to_string(), source }
}

/// The segment that ends at the next record where a write of period `every` (steps, 0:
/// none) last done at step `last` is due, from step `now`.
fn due_in(every: u64, last: u64, now: u64) -> Until {
    if every == 0 {
        return Until::End;
    }
    Until::Steps((last + every).saturating_sub(now).max(1))
}

/// The whole run as `bdem run` and Python's `bdem.run` do it, the one run sequence of
/// both: protocol steps (1)-(4) ([`crate::protocol::start`]), or the loading phase read
/// from a checkpoint (`resumed`), then [`compress_to_folder`] on `engine`. Call it inside
/// the rayon pool the run should use.
pub fn run_to_folder(
    deck: &Deck,
    resumed: Option<LoadingPhase>,
    opts: &RunOptions,
    plan: &RunPlan,
    engine: &dyn LoadingEngine,
    obs: &mut dyn Observer,
) -> Result<RunResult, RunFailure> {
    check_plan(plan)?;
    let comp = match resumed {
        Some(c) => c,
        None => crate::protocol::start(deck, opts, obs)?,
    };
    compress_to_folder(deck, comp, plan, engine, obs)
}

/// Runs compression `comp` of `deck` to its end on `engine`, segment by segment, writing
/// the checkpoints and frames of `plan` between them and the run folder at the end;
/// returns the result (its `summary.backend` is the engine's name). `obs` gets the
/// phase once, the progress of every segment, and may stop the run
/// ([`Observer::stop_requested`]: [`RunError::Interrupted`], nothing more written). Call it
/// inside the rayon pool the run should use.
pub fn compress_to_folder(
    deck: &Deck,
    mut comp: LoadingPhase,
    plan: &RunPlan,
    engine: &dyn LoadingEngine,
    obs: &mut dyn Observer,
) -> Result<RunResult, RunFailure> {
    check_plan(plan)?;
    let out = plan.out.as_deref();
    let mkdir = |out: &Path| std::fs::create_dir_all(out).map_err(io_at(out));
    let ck_path = out.map(|o| o.join(checkpoint::FILE_NAME));
    if let (true, Some(o), Some(p)) = (plan.checkpoint_every > 0, out, &ck_path) {
        mkdir(o)?;
        checkpoint::write(p, deck, &comp).map_err(io_at(p))?;
    }
    let vtk_dir = out.map(|o| o.join("vtk"));
    let mut vtk = vtk_dir.as_deref().map(VtkSeries::existing);
    let frame = |vtk: &mut Option<VtkSeries>, c: &LoadingPhase| -> Result<(), RunError> {
        if let (Some(series), Some(dir)) = (vtk.as_mut(), &vtk_dir) {
            series.write_frame(dir, &c.system).map_err(io_at(dir))?;
        }
        Ok(())
    };
    if plan.vtk_every > 0 && !plan.resumed {
        frame(&mut vtk, &comp)?;
    }
    let (mut last_ck, mut last_vtk) = (comp.steps.compression, comp.steps.compression);
    obs.phase_start("compression", comp.total_estimate());
    while !comp.done {
        let now = comp.steps.compression;
        let until = engine.natural_segment().min(due_in(plan.checkpoint_every, last_ck, now)).min(due_in(
            plan.vtk_every,
            last_vtk,
            now,
        ));
        let mut seg = engine.advance(vec![comp], until, obs).map_err(RunError::from)?;
        comp = match seg.results.pop().expect("one result per compression") {
            Ok(c) => c,
            Err(RunError::Unstable { what, last_good }) => {
                return Err(unstable(deck, out, &what, last_good, engine));
            }
            Err(e) => return Err(e.into()),
        };
        let at = comp.steps.compression;
        if !comp.done && at <= now {
            return Err(RunFailure::Stalled { engine: engine.name(), step: at });
        }
        if plan.vtk_every > 0 && at - last_vtk >= plan.vtk_every {
            frame(&mut vtk, &comp)?;
            last_vtk = at;
        }
        if let (false, true, Some(p)) = (comp.done, plan.checkpoint_every > 0, &ck_path) {
            if at - last_ck >= plan.checkpoint_every {
                checkpoint::write(p, deck, &comp).map_err(io_at(p))?;
                last_ck = at;
            }
        }
        if !comp.done && obs.stop_requested() {
            return Err(RunError::Interrupted { phase: "compression".into(), step: at }.into());
        }
    }
    obs.phase_end("compression", comp.steps.compression);
    if plan.vtk_every > 0 && last_vtk != comp.steps.compression {
        frame(&mut vtk, &comp)?;
    }
    let mut result = comp.finish();
    result.summary.backend = engine.name();
    if let Some(out) = out {
        write_run(out, &result)?;
    }
    if let (true, Some(p)) = (plan.checkpoint_every > 0 || plan.resumed, &ck_path) {
        let _ = std::fs::remove_file(p);
    }
    Ok(result)
}

/// The failure of a run the watchdog stopped, with what was saved of it in `out`: the
/// last good state as `last_good_checkpoint.bin` when the engine's is whole (the CPU's),
/// and the curve up to it.
fn unstable(
    deck: &Deck,
    out: Option<&Path>,
    what: &Instability,
    last_good: Option<Box<LoadingPhase>>,
    engine: &dyn LoadingEngine,
) -> RunFailure {
    let mut message = what.to_string();
    let (Some(good), Some(out)) = (last_good, out) else {
        return RunFailure::Unstable { message };
    };
    let saved = (|| -> Result<String, RunFailure> {
        let mut said = String::new();
        if engine.last_good_is_whole() {
            std::fs::create_dir_all(out).map_err(io_at(out))?;
            let p = out.join(LAST_GOOD_FILE_NAME);
            checkpoint::write(&p, deck, &good).map_err(io_at(&p))?;
            said.push_str(&format!(
                "\nthe last good state (step {}, eps {:.4}) is saved in {} (inspect it, or copy it to checkpoint.bin and --resume)",
                good.system.step,
                good.records.last().map(|r| r.eps_yy).unwrap_or(0.0),
                p.display()
            ));
        }
        said.push_str(&write_partial(out, what, *good, &engine.name())?);
        Ok(said)
    })();
    match saved {
        Ok(s) => message.push_str(&s),
        Err(e) => message.push_str(&format!("\n{e}")),
    }
    RunFailure::Unstable { message }
}

/// Writes the curve of a compression stopped by the watchdog up to its last good record
/// (`summary.json` names the cause in `stopped_by`) into `out`, its `summary.backend` set
/// to `backend`; returns the sentence for the message. Also what the Python package
/// writes for a stopped run (python/src/lib.rs).
pub fn write_partial(out: &Path, what: &Instability, good: LoadingPhase, backend: &str) -> Result<String, RunFailure> {
    std::fs::create_dir_all(out).map_err(io_at(out))?;
    let mut partial = good.finish_stopped(what);
    partial.summary.backend = backend.to_string();
    write_run(out, &partial)?;
    Ok(format!("\nthe curve up to that state is written to {} (summary.json says stopped_by)", out.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Checkpoints, frames and a resume need a folder: refused before anything runs,
    /// each naming its option; with a folder every engine takes them all.
    #[test]
    fn writes_without_a_folder_are_refused() {
        let plain = RunPlan { out: None, checkpoint_every: 0, vtk_every: 0, resumed: false };
        assert!(check_plan(&plain).is_ok());
        for (plan, option) in [
            (RunPlan { checkpoint_every: 100, ..plain.clone() }, "checkpoint_every"),
            (RunPlan { vtk_every: 100, ..plain.clone() }, "vtk_every"),
            (RunPlan { resumed: true, ..plain.clone() }, "resumed"),
        ] {
            let e = check_plan(&plan).unwrap_err().to_string();
            assert!(e.starts_with(option) && e.contains("run folder"), "{e}");
            assert!(check_plan(&RunPlan { out: Some("out".into()), ..plan }).is_ok());
        }
    }

    /// A write of period `every` is due at the first record `every` steps after the last
    /// (at least one step on); no period, no pause.
    #[test]
    fn writes_fall_due_at_their_period() {
        assert_eq!(due_in(0, 0, 10), Until::End);
        assert_eq!(due_in(100, 0, 0), Until::Steps(100));
        assert_eq!(due_in(100, 0, 40), Until::Steps(60));
        assert_eq!(due_in(100, 0, 100), Until::Steps(1));
        assert_eq!(due_in(100, 0, 250), Until::Steps(1));
    }
}
