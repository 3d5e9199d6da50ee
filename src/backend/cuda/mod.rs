//! The CUDA backend: NVRTC compilation, a PTX disk cache and the law kernel on device 0.
//!
//! Three parts: `libs.rs` finds and opens the libraries, `compile.rs` compiles the kernels
//! (NVRTC) through the PTX cache, `device.rs` holds the devices, loads modules and
//! launches the law kernel; this file has the kernel sources, the tuning macros and what they share.
//!
//! # Loading
//!
//! Nothing of CUDA is needed to build or to run bdem. The CUDA driver (`libcuda.so.1`) and
//! NVRTC (`libnvrtc.so.*`) are opened at run time through [cudarc] in its `dynamic-loading`
//! mode. cudarc opens them by bare file name (so only through `LD_LIBRARY_PATH` and the
//! linker cache) and panics when none is found; this module therefore
//!
//! 1. searches for the library itself (see [`nvrtc_search_paths`] and
//!    [`driver_search_paths`]: the linker's own search first, then the CUDA toolkit
//!    folders `/usr/local/cuda*/lib64` and `/usr/local/cuda*/targets/*/lib`, the system
//!    library folders and pip's `site-packages/nvidia/{cu13,cuda_nvrtc,cu12}/lib`) and opens
//!    it by its full path. The dynamic linker then answers cudarc's later `dlopen` of the
//!    bare soname (`libnvrtc.so.12`, `libnvrtc.so.13`, `libcuda.so.1`) with the library
//!    already loaded, so no `LD_LIBRARY_PATH` is needed;
//!    NVRTC's `libnvrtc-builtins.so.X.Y`, which NVRTC 13 `dlopen`s by bare name, is opened
//!    the same way from the folder of the loaded NVRTC;
//! 2. asks cudarc whether it now finds the library (`is_culib_present`) before any call
//!    that could panic, and returns an `Err` with the places searched when not;
//! 3. runs every cudarc call inside [`std::panic::catch_unwind`], so a panic in cudarc
//!    (a missing symbol, say) becomes an `Err` as well.
//!
//! `BDEM_NVRTC_LIB` and `BDEM_CUDA_DRIVER_LIB` name a library file explicitly; they are
//! tried first.
//!
//! # Versions
//!
//! cudarc is built with its `cuda-13000` bindings. The NVRTC and driver entry points used
//! here (`nvrtcCreateProgram`, `nvrtcCompileProgram`, `nvrtcGetPTX`, `nvrtcVersion`, ...,
//! `cuInit`, `cuModuleLoadData`, `cuLaunchKernel`, ...) have the same C signatures in CUDA
//! 12 and 13, and with a CUDA 13 binding cudarc's list of NVRTC sonames contains both
//! `libnvrtc.so.13` and `libnvrtc.so.12`: one binary serves NVRTC 13.0 with the 13.0
//! driver on the GPU machine and pip's NVRTC 12.x (`pip install nvidia-cuda-nvrtc-cu12`)
//! in CI. The kernels are compiled for the device's own `compute_XY`, so the driver's JIT
//! turns the PTX into machine code.
//!
//! # Floating point
//!
//! Kernels are compiled with `--fmad=false`: NVRTC then emits every double `*`, `+`, `-`
//! as a separately rounded PTX instruction (`mul.rn`, `add.rn`, ...), which `ptxas` does
//! not fuse, so `kernels/law.cuh` rounds like the Rust law (Rust never contracts either).
//! `/` and `sqrt` of doubles are correctly rounded on both sides.

pub use super::error::{CudaError, Library, Tried, NVRTC_INSTALL_HINT};
use super::layout::{KernelPairOutcome, PairInput};
use crate::physics::law::{ContactParams, PairState};
use cudarc::driver::{CudaContext, CudaFunction, CudaStream, DeviceRepr, LaunchConfig, PushKernelArg, ValidAsZeroBits};
use sha2::{Digest, Sha256};
use std::ffi::{c_char, c_int, CStr, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, OnceLock};

mod compile;
mod device;
mod libs;
pub use compile::*;
pub use device::*;
pub use libs::*;

/// Source of `kernels/law.cuh`, the law as a device function, embedded at build time.
pub const LAW_HEADER: &str = include_str!("../../../kernels/law.cuh");

/// Source of `kernels/law_eval.cu`, the kernel `law_eval_f64` (one thread per pair).
pub const LAW_EVAL_SOURCE: &str = include_str!("../../../kernels/law_eval.cu");

/// Source of `kernels/batch.cuh`, the structs of the step pipeline.
pub const BATCH_HEADER: &str = include_str!("../../../kernels/batch.cuh");
/// Source of `kernels/integrate.cuh`, velocity Verlet.
pub const INTEGRATE_HEADER: &str = include_str!("../../../kernels/integrate.cuh");
/// Source of `kernels/reduce.cuh`, the record reduction and the early stop.
pub const REDUCE_HEADER: &str = include_str!("../../../kernels/reduce.cuh");
/// Source of `kernels/grid_sort.cuh`, binning and counting sort.
pub const GRID_SORT_HEADER: &str = include_str!("../../../kernels/grid_sort.cuh");
/// Source of `kernels/neighbor_list.cuh`, the list rebuild with history.
pub const NEIGHBOR_LIST_HEADER: &str = include_str!("../../../kernels/neighbor_list.cuh");
/// Source of `kernels/step.cu`, the kernel `bdem_step` (forces, gather, integration).
pub const STEP_SOURCE: &str = include_str!("../../../kernels/step.cu");
/// Source of `kernels/maintain.cu`, the kernel `bdem_maintain` (records, stop, rebuild).
pub const MAINTAIN_SOURCE: &str = include_str!("../../../kernels/maintain.cu");

/// The headers every kernel may `#include`, as (include name, source). NVRTC is handed
/// them by [`compile_ptx`], so the `.cu` files stay plain CUDA that `nvcc -I kernels`
/// compiles too.
pub const HEADERS: &[(&str, &str)] = &[
    ("law.cuh", LAW_HEADER),
    ("batch.cuh", BATCH_HEADER),
    ("integrate.cuh", INTEGRATE_HEADER),
    ("reduce.cuh", REDUCE_HEADER),
    ("grid_sort.cuh", GRID_SORT_HEADER),
    ("neighbor_list.cuh", NEIGHBOR_LIST_HEADER),
];

/// Every kernel source of `kernels/` as (file name, source); `tests/kernels_compile.rs`
/// checks that this list and the folder agree.
pub const KERNEL_SOURCES: &[(&str, &str)] =
    &[("law_eval.cu", LAW_EVAL_SOURCE), ("step.cu", STEP_SOURCE), ("maintain.cu", MAINTAIN_SOURCE)];

/// Name of the kernel of [`LAW_EVAL_SOURCE`].
pub const LAW_EVAL_KERNEL: &str = "law_eval_f64";

/// Options passed to NVRTC besides `-arch`: no fused multiply-add (bitwise parity with
/// the CPU), C++14, and the IEEE defaults for division, square root and denormals spelt
/// out (they only change `float`, which the kernels do not use).
pub const NVRTC_OPTIONS: &[&str] =
    &["--fmad=false", "--std=c++14", "--prec-div=true", "--prec-sqrt=true", "--ftz=false"];

/// Threads per block of the law kernel.
pub const BLOCK_SIZE: u32 = 256;

/// Environment variable of tuning macros for the kernels, for experiments on a device:
/// space-separated `NAME=VALUE` pairs of the macros in [`KERNEL_TUNING_MACROS`], e.g.
/// `BDEM_STEP_MIN_BLOCKS=6` (the occupancy hint of kernels/step.cu). Each becomes a `-D`
/// option; the PTX cache key includes them. These macros change register allocation,
/// scheduling and where a value is stored only, never an arithmetic operation, so results
/// are the same bits with any setting. Other macros of the kernels are not accepted: some
/// (`BDEM_MAINT_THREADS`) must match the launch configuration of the Rust side. Unset or
/// empty: none.
pub const ENV_KERNEL_DEFINES: &str = "BDEM_KERNEL_DEFINES";

/// The macros [`ENV_KERNEL_DEFINES`] may set, with the values allowed (inclusive; the
/// built-in values are those of kernels/step.cu): the occupancy hints of the fused step
/// and of the pair pass (blocks of 128 threads per SM; at most 16 fit the 2,048 threads of
/// an SM), the fused step's prefetch of the next neighbour, and the pair pass's twin stores.
pub const KERNEL_TUNING_MACROS: &[(&str, u32, u32)] = &[
    ("BDEM_STEP_MIN_BLOCKS", 1, 16),
    ("BDEM_PAIRS_MIN_BLOCKS", 1, 16),
    ("BDEM_STEP_PREFETCH", 0, 1),
    ("BDEM_PAIRS_TWIN", 0, 1),
];

/// The `-D` options of [`ENV_KERNEL_DEFINES`] parsed from `text`, or an error naming the
/// variable, the offending entry and what is allowed ([`KERNEL_TUNING_MACROS`]):
/// [`CudaError::KernelDefine`].
pub fn parse_kernel_defines(text: &str) -> Result<Vec<String>, CudaError> {
    text.split_whitespace()
        .map(|d| {
            // digits only: u32's parse also takes a leading '+'
            let known = d.split_once('=').is_some_and(|(name, value)| {
                value.bytes().all(|b| b.is_ascii_digit())
                    && KERNEL_TUNING_MACROS
                        .iter()
                        .any(|&(n, lo, hi)| n == name && value.parse::<u32>().is_ok_and(|v| (lo..=hi).contains(&v)))
            });
            if known {
                Ok(format!("-D{d}"))
            } else {
                let allowed = KERNEL_TUNING_MACROS.iter().map(|(n, lo, hi)| format!("{n}={lo}..{hi}")).collect();
                Err(CudaError::KernelDefine { variable: ENV_KERNEL_DEFINES, entry: d.to_string(), allowed })
            }
        })
        .collect()
}

/// The `-D` options of [`ENV_KERNEL_DEFINES`] as set in this process (see
/// [`parse_kernel_defines`]).
pub fn kernel_defines() -> Result<Vec<String>, CudaError> {
    parse_kernel_defines(&std::env::var(ENV_KERNEL_DEFINES).unwrap_or_default())
}

/// Environment variable naming the NVRTC library file to use (tried first).
pub const ENV_NVRTC_LIB: &str = "BDEM_NVRTC_LIB";

/// Environment variable naming the CUDA driver library file to use (tried first).
pub const ENV_DRIVER_LIB: &str = "BDEM_CUDA_DRIVER_LIB";

// SAFETY: plain `#[repr(C)]` structs of f64 and u32/i32 fields with explicit padding
// fields, no pointers and no invalid bit patterns; their layout is the one of the
// structs of kernels/law.cuh (checked by backend::layout and tests/kernel_layout.rs).
unsafe impl DeviceRepr for ContactParams {}
// SAFETY: as above.
unsafe impl DeviceRepr for PairState {}
// SAFETY: as above.
unsafe impl DeviceRepr for PairInput {}
// SAFETY: as above.
unsafe impl DeviceRepr for KernelPairOutcome {}
// SAFETY: all-zero bits are a valid KernelPairOutcome (zeros, BROKE_NONE).
unsafe impl ValidAsZeroBits for KernelPairOutcome {}

/// Runs `f`, turning a panic (of cudarc) into [`CudaError::Panicked`] during `what`.
pub(super) fn guarded<T>(what: &str, f: impl FnOnce() -> Result<T, CudaError>) -> Result<T, CudaError> {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(r) => r,
        Err(payload) => {
            let msg = payload
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| payload.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_else(|| "unknown panic".to_string());
            Err(CudaError::Panicked { during: what.to_string(), message: msg })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arch_option_accepts_the_usual_spellings() {
        assert_eq!(arch_option("compute_90").unwrap(), "-arch=compute_90");
        assert_eq!(arch_option("sm_80").unwrap(), "-arch=sm_80");
        assert_eq!(arch_option("90").unwrap(), "-arch=compute_90");
        assert!(arch_option("").is_err());
        assert!(arch_option("compute_9 0").is_err());
    }

    #[test]
    fn cache_key_depends_on_source_arch_defines_and_version() {
        let a = ptx_cache_key("x", "compute_90", &[], (12, 9));
        assert_eq!(a.len(), 64);
        assert_eq!(a, ptx_cache_key("x", "compute_90", &[], (12, 9)));
        assert_ne!(a, ptx_cache_key("y", "compute_90", &[], (12, 9)));
        assert_ne!(a, ptx_cache_key("x", "compute_80", &[], (12, 9)));
        assert_ne!(a, ptx_cache_key("x", "compute_90", &[], (13, 0)));
        assert_ne!(a, ptx_cache_key("x", "compute_90", &["-DBDEM_STEP_MIN_BLOCKS=5".into()], (12, 9)));
    }

    #[test]
    fn kernel_defines_are_checked() {
        assert_eq!(parse_kernel_defines("").unwrap(), Vec::<String>::new());
        assert_eq!(
            parse_kernel_defines(" BDEM_STEP_MIN_BLOCKS=6  BDEM_PAIRS_TWIN=0 BDEM_STEP_PREFETCH=1 ").unwrap(),
            ["-DBDEM_STEP_MIN_BLOCKS=6", "-DBDEM_PAIRS_TWIN=0", "-DBDEM_STEP_PREFETCH=1"]
        );
        assert_eq!(parse_kernel_defines("BDEM_PAIRS_MIN_BLOCKS=16").unwrap(), ["-DBDEM_PAIRS_MIN_BLOCKS=16"]);
        // each is a macro of the step kernels with a built-in default that a -D replaces
        for (name, _, _) in KERNEL_TUNING_MACROS {
            assert!(STEP_SOURCE.contains(&format!("#ifndef {name}\n#define {name} ")), "{name} in step.cu");
        }
        for bad in [
            "STEP=1",
            "BDEM_=1",
            "BDEM_X2=0",
            // must match the Rust side's launch of bdem_maintain: not a tuning macro
            "BDEM_MAINT_THREADS=512",
            "BDEM_STEP_MIN_BLOCKS",
            "BDEM_STEP_MIN_BLOCKS=",
            "BDEM_STEP_MIN_BLOCKS=0",
            "BDEM_STEP_MIN_BLOCKS=17",
            "BDEM_STEP_MIN_BLOCKS=+6",
            "BDEM_STEP_MIN_BLOCKS=6;rm",
            "BDEM_PAIRS_TWIN=2",
            "BDEM_PAIRS_TWIN=-1",
            "bdem_pairs_twin=1",
            "-DBDEM_PAIRS_TWIN=1",
        ] {
            let e = parse_kernel_defines(bad).unwrap_err().to_string();
            assert!(e.contains(ENV_KERNEL_DEFINES) && e.contains(bad) && e.contains("BDEM_PAIRS_TWIN=0..1"), "{e}");
        }
    }

    #[test]
    fn eval_rejects_bad_input_without_a_device() {
        let p = [ContactParams { k_r: 1.0, k_a: 1.0, k_t: 1.0, d_crit: 1.0, mu: 0.5, rotation: 0, _pad: 0 }];
        let mut st = [PairState::default()];
        let bad = [PairInput { param: 1, ..Default::default() }];
        let e = eval_pairs_gpu(&p, &bad, &mut st).unwrap_err();
        assert!(matches!(e, CudaError::ParamOutOfRange { pair: 0, index: 1, sets: 1 }), "{e}");
        assert_eq!(e.to_string(), "pair 0: param index 1 out of range (1 sets)");
        assert!(eval_pairs_gpu(&p, &[], &mut []).unwrap().is_empty());
        assert!(eval_pairs_gpu(&p, &[PairInput::default(); 2], &mut st).is_err());
    }
}
