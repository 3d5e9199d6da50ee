//! The CUDA engine of the compression phase ([`CudaEngine`]): the
//! [`LoadingEngine`] that runs a segment of a batch of compressions on one device
//! ([`super::gpu_batch::compress_batch`]), and [`Selected::engine`], the engine a
//! command's backend choice gives.

use super::choice::{Device, Selected};
use super::gpu_batch::{compress_batch, GpuOptions};
use crate::protocol::loading::engine::{CpuEngine, LoadingEngine, Segment, SegmentError, SegmentTiming, Until};
use crate::protocol::EngineFailure;
use crate::protocol::{LoadingPhase, Observer};

/// The CUDA engine on one device: every segment one device run of the compressions
/// given (a batch, each sample as alone: tests/gpu_step_parity.rs), paused at their first
/// record `Until::Steps` on (`GpuOptions::pause_after`).
#[derive(Clone, Debug)]
pub struct CudaEngine {
    /// The device, as [`super::select`] opened it.
    pub device: Device,
    /// The run's options (`device` and `pause_after` are set from the engine and the
    /// segment at each call).
    pub options: GpuOptions,
}

impl CudaEngine {
    /// The engine on `device` with the default options.
    pub fn on(device: Device) -> CudaEngine {
        CudaEngine { device, options: GpuOptions::default() }
    }
}

/// Progress of one segment as the phase's: steps counted from the phase's start (the
/// compression's step at the segment's start added, when the segment runs one), the
/// device run's own phase reports dropped (the caller reports the phase once).
struct SegmentProgress<'a> {
    inner: &'a mut dyn Observer,
    offset: u64,
}

impl Observer for SegmentProgress<'_> {
    fn progress(&mut self, done: u64, message: &str) {
        self.inner.progress(self.offset + done, message);
    }

    fn stop_requested(&self) -> bool {
        self.inner.stop_requested()
    }
}

impl LoadingEngine for CudaEngine {
    fn name(&self) -> String {
        format!("cuda ({}, device {})", self.device.name, self.device.ordinal)
    }

    fn natural_segment(&self) -> Until {
        Until::End
    }

    fn last_good_is_whole(&self) -> bool {
        false
    }

    fn advance(&self, comps: Vec<LoadingPhase>, until: Until, obs: &mut dyn Observer) -> Result<Segment, SegmentError> {
        let pause_after = match until {
            Until::End => None,
            Until::Steps(n) => Some(n.max(1)),
        };
        let opts = GpuOptions { device: self.device.ordinal, pause_after, ..self.options };
        let offset = if comps.len() == 1 { comps[0].steps.compression } else { 0 };
        let mut progress = SegmentProgress { inner: obs, offset };
        let out = compress_batch(comps, &opts, &mut progress)
            .map_err(|e| SegmentError::Gpu(EngineFailure::new(e.on_device(self.device.ordinal))))?;
        let st = &out.stats;
        let timing = SegmentTiming {
            particles: st.particles,
            setup_s: st.setup_time.as_secs_f64(),
            setup_split: st.setup_split,
            run_s: st.run_time.as_secs_f64(),
            finish_s: st.finish_time.as_secs_f64(),
            device_bytes: st.device_bytes,
        };
        Ok(Segment { results: out.results, timing })
    }
}

impl Selected {
    /// The engine of this choice: the CUDA engine on the first device, or the CPU's.
    pub fn engine(&self) -> Box<dyn LoadingEngine> {
        match self.devices.first() {
            Some(d) => Box::new(CudaEngine::on(d.clone())),
            None => Box::new(CpuEngine),
        }
    }

    /// One engine per device (a study's workers), or the CPU's alone.
    pub fn engines(&self) -> Vec<Box<dyn LoadingEngine>> {
        if self.devices.is_empty() {
            return vec![Box::new(CpuEngine)];
        }
        self.devices.iter().map(|d| Box::new(CudaEngine::on(d.clone())) as Box<dyn LoadingEngine>).collect()
    }
}
