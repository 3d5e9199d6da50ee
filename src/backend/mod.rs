//! Compute backends of the pair law.
//!
//! The CPU backend is [`crate::physics::law::evaluate_pair`] itself. [`cuda`] is its CUDA twin:
//! `kernels/law.cuh` transcribes the same law operation by operation, `kernels/*.cu` are
//! the kernels, compiled at run time by NVRTC and launched through the CUDA driver API,
//! both loaded with `dlopen`, so bdem builds and runs where CUDA is absent (every CUDA
//! entry point then returns an `Err`).
//!
//! [`choice`] is the CPU-or-CUDA choice of every command ([`select`]); [`error`] the
//! errors of the CUDA backend ([`error::CudaError`]).
//!
//! [`layout`] holds the plain `#[repr(C)]` structs that cross the host/device boundary
//! besides [`crate::physics::law::ContactParams`] and [`crate::physics::law::PairState`], and the layout
//! contract both sides check (re-exported here: [`PairInput`], [`KernelPairOutcome`]).

pub(crate) mod arrays;
pub mod batch;
pub mod choice;
pub mod cuda;
pub mod engine;
pub mod error;
pub mod gpu_batch;
pub mod gpu_bench;
pub mod layout;
pub mod readback;

pub use choice::{
    cuda_supports, parse_gpus, probe_device, select, AskedBy, BackendChoice, BackendError, CudaUnsupported, Device,
    Fallback, Requested, Selected,
};
pub use layout::{KernelPairOutcome, PairInput, BROKE_NONE, BROKE_SHEAR, BROKE_TENSION};
