//! One compression run to its run folder, as `bdem run` does it: on the CPU with a
//! checkpoint (`checkpoint.bin`, written atomically) at least every `checkpoint_every`
//! compression steps and a ParaView frame at least every `vtk_every`, or on the CUDA
//! backend in one device run; then `stress_strain.csv`, `breaks.csv` and `summary.json`
//! (`output::run_dir::write_run`), and the checkpoint removed.
//!
//! A run that the watchdog stops ([`crate::watchdog`]) loses nothing it had: the curve up to
//! the last good record is written to the folder (`summary.json` says `stopped_by`), and on
//! the CPU the last good state is kept in `last_good_checkpoint.bin`, which `--resume`
//! takes once copied to `checkpoint.bin`.

use crate::backend::gpu_batch::{compress_batch, GpuOptions};
use crate::backend::Selected;
use crate::checkpoint;
use crate::deck::Deck;
use crate::output::run_dir::write_run;
use crate::output::run_dir::OutputError;
use crate::output::vtk::VtkSeries;
use crate::protocol::uniaxial::{Compression, Observer, RunError, RunResult};
use crate::watchdog::Instability;
use std::path::{Path, PathBuf};

/// The file that keeps the last good state of a run the watchdog stopped on the CPU.
pub const LAST_GOOD_FILE_NAME: &str = "last_good_checkpoint.bin";

/// How to run and where to write; `checkpoint_every` and `vtk_every` count compression
/// steps (0: none).
#[derive(Clone, Debug)]
pub struct RunPlan {
    /// The run folder (created; every file in it written atomically).
    pub out: PathBuf,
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
    /// An option the backend cannot honour (the CUDA backend runs the compression without
    /// host stops, so no checkpoints, frames or resume).
    #[error("{0}")]
    Unsupported(String),
    /// The watchdog stopped the run; the message says what was detected and what was
    /// saved (the partial curve, the last good state).
    #[error("{message}")]
    Unstable {
        /// What was detected and where the saved state and curve are.
        message: String,
    },
    /// Any other failure of the run (deck, engine, device, a checkpoint not written).
    #[error(transparent)]
    Run(#[from] RunError),
    /// The run folder could not be written.
    #[error(transparent)]
    Output(#[from] OutputError),
}

/// Refuses, before anything runs, the options the CUDA backend cannot honour.
pub fn check_backend(plan: &RunPlan, backend: &Selected) -> Result<(), RunFailure> {
    if !backend.is_cuda() {
        return Ok(());
    }
    for (flag, set) in [
        ("--checkpoint-every", plan.checkpoint_every > 0),
        ("--vtk-every", plan.vtk_every > 0),
        ("--resume", plan.resumed),
    ] {
        if set {
            return Err(RunFailure::Unsupported(format!(
                "{flag} is not supported with the CUDA backend (it runs the compression without host stops): use --backend cpu"
            )));
        }
    }
    Ok(())
}

fn io_at(path: &Path) -> impl FnOnce(std::io::Error) -> RunError + '_ {
    move |source| RunError::Checkpoint { path: path.display().to_string(), source }
}

/// Runs compression `comp` of `deck` to its end on `backend` and writes the run folder of
/// `plan`; returns the result written (its `summary.backend` is the backend's name).
/// Call it inside the rayon pool the run should use.
pub fn compress_to_folder(
    deck: &Deck,
    mut comp: Compression,
    plan: &RunPlan,
    backend: &Selected,
    obs: &mut dyn Observer,
) -> Result<RunResult, RunFailure> {
    check_backend(plan, backend)?;
    let out = plan.out.as_path();
    let mkdir = || std::fs::create_dir_all(out).map_err(io_at(out));
    let ck_path = out.join(checkpoint::FILE_NAME);
    if plan.checkpoint_every > 0 {
        mkdir()?;
        checkpoint::write(&ck_path, deck, &comp).map_err(io_at(&ck_path))?;
    }
    let vtk_dir = out.join("vtk");
    let mut vtk = VtkSeries::existing(&vtk_dir);
    if plan.vtk_every > 0 && !plan.resumed {
        vtk.write_frame(&vtk_dir, &comp.system).map_err(io_at(&vtk_dir))?;
    }
    let (mut last_ck, mut last_vtk) = (comp.steps.compression, comp.steps.compression);
    if let (false, Some(device)) = (comp.done, backend.devices.first()) {
        let opts = GpuOptions { device: device.ordinal, ..GpuOptions::default() };
        let batch = compress_batch(vec![comp.clone()], &opts, obs).map_err(RunError::Gpu)?;
        match batch.results.into_iter().next().expect("one result per sample") {
            Ok(c) => comp = c,
            Err(RunError::Unstable { what, last_good }) => {
                let mut message = what.to_string();
                if let Some(good) = last_good {
                    // The device stops at the failing record; its particles are those of
                    // that record, so no checkpoint, but the curve before it is kept.
                    message.push_str(&write_partial(out, &what, *good, &backend.name())?);
                }
                return Err(RunFailure::Unstable { message });
            }
            Err(e) => return Err(e.into()),
        }
    }
    if !comp.done {
        let r = comp.run(obs, &mut |c| {
            if plan.vtk_every > 0 && c.steps.compression - last_vtk >= plan.vtk_every {
                vtk.write_frame(&vtk_dir, &c.system).map_err(io_at(&vtk_dir))?;
                last_vtk = c.steps.compression;
            }
            if plan.checkpoint_every > 0 && c.steps.compression - last_ck >= plan.checkpoint_every {
                checkpoint::write(&ck_path, deck, c).map_err(io_at(&ck_path))?;
                last_ck = c.steps.compression;
            }
            Ok(true)
        });
        if let Err(RunError::Unstable { what, last_good }) = r {
            let mut message = what.to_string();
            if let Some(good) = last_good {
                mkdir()?;
                let p = out.join(LAST_GOOD_FILE_NAME);
                checkpoint::write(&p, deck, &good).map_err(io_at(&p))?;
                message.push_str(&format!(
                    "\nthe last good state (step {}, eps {:.4}) is saved in {} (inspect it, or copy it to checkpoint.bin and --resume)",
                    good.system.step,
                    good.records.last().map(|r| r.eps_yy).unwrap_or(0.0),
                    p.display()
                ));
                message.push_str(&write_partial(out, &what, *good, &backend.name())?);
            }
            return Err(RunFailure::Unstable { message });
        }
        r?;
    }
    if plan.vtk_every > 0 && last_vtk != comp.steps.compression {
        vtk.write_frame(&vtk_dir, &comp.system).map_err(io_at(&vtk_dir))?;
    }
    let mut result = comp.finish();
    result.summary.backend = backend.name();
    write_run(out, &result)?;
    if plan.checkpoint_every > 0 || plan.resumed {
        let _ = std::fs::remove_file(&ck_path);
    }
    Ok(result)
}

/// Writes the curve of a compression stopped by the watchdog up to its last good record
/// (`summary.json` names the cause in `stopped_by`) into `out`, its `summary.backend` set
/// to `backend`; returns the sentence for the message. Also what the Python package
/// writes for a stopped run (python/src/lib.rs).
pub fn write_partial(out: &Path, what: &Instability, good: Compression, backend: &str) -> Result<String, RunFailure> {
    std::fs::create_dir_all(out).map_err(io_at(out))?;
    let mut partial = good.finish_stopped(what);
    partial.summary.backend = backend.to_string();
    write_run(out, &partial)?;
    Ok(format!("\nthe curve up to that state is written to {} (summary.json says stopped_by)", out.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The CUDA backend runs without host stops: checkpoints, frames and resume are
    /// refused before anything runs, each naming its flag; the CPU takes them all.
    #[test]
    fn cuda_refuses_host_stops() {
        let device = crate::backend::Device { ordinal: 0, name: "test".into() };
        let cuda = Selected { devices: vec![device], fallback: None, asked_by: None };
        let cpu = Selected::cpu();
        let plain = RunPlan { out: "out".into(), checkpoint_every: 0, vtk_every: 0, resumed: false };
        assert!(check_backend(&plain, &cuda).is_ok());
        for (plan, flag) in [
            (RunPlan { checkpoint_every: 100, ..plain.clone() }, "--checkpoint-every"),
            (RunPlan { vtk_every: 100, ..plain.clone() }, "--vtk-every"),
            (RunPlan { resumed: true, ..plain.clone() }, "--resume"),
        ] {
            let e = check_backend(&plan, &cuda).unwrap_err().to_string();
            assert!(e.starts_with(flag) && e.contains("--backend cpu"), "{e}");
            assert!(check_backend(&plan, &cpu).is_ok());
        }
    }
}
