//! The errors of the CUDA backend: finding and opening its libraries, compiling the
//! kernels, the devices and their calls, and a device run (the batch that cannot be built,
//! the reserve a sample outgrew, the segment that made no progress).
//!
//! A leaf module (it names no other module of the crate); [`crate::protocol::RunError::Gpu`]
//! carries a [`CudaError`] boxed, so that the protocol names no backend type. Every message is the one the CLI printed when these errors were strings; a
//! variant's cause (a [`DriverError`], a nested [`CudaError`]) is part of its message, not
//! a [`std::error::Error::source`], so that `anyhow`'s `{:#}` prints it once.

use cudarc::driver::sys::CUresult;
use cudarc::driver::DriverError;
use cudarc::nvrtc::sys::nvrtcResult;
use std::fmt::Write as _;
use std::path::PathBuf;

/// The hint printed when NVRTC cannot be found.
pub const NVRTC_INSTALL_HINT: &str =
    "install the CUDA toolkit, or `pip install nvidia-cuda-nvrtc-cu12`, or set BDEM_NVRTC_LIB to libnvrtc.so.*";

/// A CUDA library bdem opens at run time.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Library {
    /// NVRTC (`libnvrtc.so.*`), the run-time compiler.
    Nvrtc,
    /// The CUDA driver (`libcuda.so.1`).
    Driver,
}

impl std::fmt::Display for Library {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Library::Nvrtc => "libnvrtc",
            Library::Driver => "the CUDA driver (libcuda.so.1)",
        })
    }
}

/// One place where a library was looked for, and why it did not open there.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Tried {
    /// The file, or the bare soname handed to the dynamic linker.
    pub path: PathBuf,
    /// The loader's answer (`dlerror`).
    pub why: String,
}

/// Why the CUDA backend could not do what was asked.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum CudaError {
    /// A library was found nowhere: which, and every place tried.
    #[error("{}", not_found(*.library, .tried))]
    LibraryNotFound {
        /// The library.
        library: Library,
        /// Each place tried, in order.
        tried: Vec<Tried>,
    },
    /// A library was opened by its full path, but cudarc does not find it under the names
    /// it looks for (an unexpected soname).
    #[error("{}", unexpected_soname(*.library, .path))]
    UnexpectedSoname {
        /// The library.
        library: Library,
        /// The file opened.
        path: PathBuf,
    },
    /// An NVRTC call other than the compilation failed.
    #[error("{call} failed: {message}")]
    Nvrtc {
        /// The call (`nvrtcCreateProgram`, `nvrtcGetPTX`, ...).
        call: &'static str,
        /// Its result code.
        code: nvrtcResult,
        /// NVRTC's text for the code.
        message: String,
    },
    /// NVRTC refused a kernel: its log.
    #[error("NVRTC failed ({message}) with options `{options}`:\n{log}")]
    Compile {
        /// The result code of `nvrtcCompileProgram`.
        code: nvrtcResult,
        /// NVRTC's text for the code.
        message: String,
        /// The options, space-separated.
        options: String,
        /// The compilation log.
        log: String,
    },
    /// NVRTC compiled a kernel with warnings, which bdem treats as errors: its log.
    #[error("NVRTC warnings (treated as errors) with options `{options}`:\n{log}")]
    CompileWarnings {
        /// The options, space-separated.
        options: String,
        /// The compilation log.
        log: String,
    },
    /// A kernel module compiled for none of the architectures tried.
    #[error("could not compile {}:\n{}", .kernels, list_attempts(.attempts))]
    NoArchitecture {
        /// The kernels of the module, comma-separated.
        kernels: String,
        /// Each architecture tried and why it failed.
        attempts: Vec<(String, CudaError)>,
    },
    /// NVRTC returned PTX that is not UTF-8.
    #[error("NVRTC returned PTX that is not UTF-8")]
    PtxNotUtf8,
    /// A string handed to NVRTC contains a NUL byte.
    #[error("{what} contains a NUL byte")]
    NulByte {
        /// Which string (the kernel source, a header, an option).
        what: &'static str,
    },
    /// A GPU architecture that is not of the form `compute_XY`, `sm_XY` or `XY`.
    #[error("invalid GPU architecture {arch:?} (expected e.g. compute_90, sm_90 or 90)")]
    InvalidArch {
        /// The value given.
        arch: String,
    },
    /// An entry of `BDEM_KERNEL_DEFINES` that is not an allowed tuning macro.
    #[error("{variable}: entry {entry:?} is not allowed: expected NAME=VALUE, one of {}", .allowed.join(", "))]
    KernelDefine {
        /// The environment variable.
        variable: &'static str,
        /// The entry refused.
        entry: String,
        /// The macros allowed, as `NAME=LO..HI`.
        allowed: Vec<String>,
    },
    /// A setting of the environment with a value that is not allowed.
    #[error("{variable} = {value:?}: allowed values are {allowed}")]
    Setting {
        /// The environment variable.
        variable: &'static str,
        /// Its value.
        value: String,
        /// The values allowed, in words.
        allowed: &'static str,
    },
    /// cudarc panicked (a missing symbol, say); the panic was caught.
    #[error("{during}: cudarc panicked: {message}")]
    Panicked {
        /// What bdem was doing.
        during: String,
        /// The panic's message.
        message: String,
    },
    /// A device ordinal beyond the devices bdem addresses.
    #[error("CUDA device {ordinal}: bdem addresses at most {max} devices")]
    OrdinalTooLarge {
        /// The ordinal asked for.
        ordinal: usize,
        /// The most devices bdem addresses.
        max: usize,
    },
    /// The device could not be opened (no such device, no context).
    #[error("no usable CUDA device {ordinal}: {error}")]
    NoDevice {
        /// The device.
        ordinal: usize,
        /// The driver's error.
        error: DriverError,
    },
    /// A driver call failed.
    #[error("{call}: {error}")]
    Driver {
        /// The call, or what bdem was doing with it ("uploading the batch").
        call: &'static str,
        /// The driver's error (its code: `error.0`).
        error: DriverError,
    },
    /// The device ran out of memory (`CUDA_ERROR_OUT_OF_MEMORY`).
    #[error("{call}: {error}")]
    OutOfMemory {
        /// What bdem was allocating or copying.
        call: &'static str,
        /// The driver's error.
        error: DriverError,
    },
    /// The driver refused a compiled module.
    #[error(
        "cuModuleLoadData failed: {error} (CUDA_ERROR_UNSUPPORTED_PTX_VERSION means the NVRTC at {nvrtc} is newer \
         than the driver, CUDA {}.{})",
        .driver_version / 1000,
        (.driver_version % 1000) / 10
    )]
    ModuleLoad {
        /// The driver's error.
        error: DriverError,
        /// The NVRTC library that compiled it.
        nvrtc: String,
        /// The driver's CUDA version (13000 for 13.0).
        driver_version: i32,
    },
    /// A kernel is missing from its module.
    #[error("{name} not in module: {error}")]
    MissingKernel {
        /// The kernel.
        name: String,
        /// The driver's error.
        error: DriverError,
    },
    /// The step module holds no kernel.
    #[error("the step module has no kernel")]
    EmptyModule,
    /// The captured step graph is empty.
    #[error("the captured step graph is empty")]
    EmptyGraph,
    /// The law kernel's inputs and states differ in length.
    #[error("{inputs} inputs but {states} states")]
    LengthMismatch {
        /// Inputs.
        inputs: usize,
        /// States.
        states: usize,
    },
    /// The law kernel was given pairs but no contact parameters.
    #[error("no contact parameters")]
    NoContactParams,
    /// A pair's parameter index is out of the table.
    #[error("pair {pair}: param index {index} out of range ({sets} sets)")]
    ParamOutOfRange {
        /// The pair.
        pair: usize,
        /// Its index.
        index: u32,
        /// Parameter sets in the table.
        sets: usize,
    },
    /// More pairs than one launch of the law kernel takes.
    #[error("too many pairs for one launch")]
    TooManyPairs,
    /// More parameter sets than the law kernel indexes.
    #[error("too many parameter sets")]
    TooManyParamSets,
    /// The compressions do not fit one batch.
    #[error(transparent)]
    Batch(#[from] BatchError),
    /// A device run must start at a record step.
    #[error(
        "a device run starts at a record step: compression step {step} is not a multiple of the record interval \
         {interval}"
    )]
    NotAtRecordStep {
        /// The compression's step.
        step: u64,
        /// Its record interval.
        interval: u64,
    },
    /// A particle outgrew the neighbour slots reserved per particle.
    #[error("a particle has {neighbours} neighbours, more than the {slots} slots reserved per particle")]
    NeighbourCapacity {
        /// The neighbours it had.
        neighbours: u32,
        /// The slots per particle.
        slots: u32,
    },
    /// A particle's position is not finite (the grid's bounding box is not). A sample
    /// spread over more cells than reserved is not an error: kernels/grid_sort.cuh bins
    /// it into a window of the reserve's size.
    #[error("a particle has a non-finite position: the run has become unstable (time step above the bound, or stiffness too high)")]
    NonFinitePosition,
    /// The sample wrote more records than reserved.
    #[error("more than the {records} records reserved")]
    RecordCapacity {
        /// The records reserved.
        records: u32,
    },
    /// The sample logged more break events than it has bonds.
    #[error("more break events than bonds")]
    EventCapacity,
    /// The device stopped a sample with an error code bdem does not know.
    #[error("device error code {0}")]
    DeviceCode(u32),
    /// A sample still ran when the batch's launches were spent.
    #[error("the sample was still running after {steps} steps (the launch budget of the batch)")]
    LaunchBudget {
        /// The sample's steps.
        steps: u64,
    },
    /// A device segment of a study handed a compression back without a step done.
    #[error("a device segment made no progress (compression step {step})")]
    NoProgress {
        /// The compression's step.
        step: u64,
    },
    /// An error on one device of several.
    #[error("device {ordinal}: {error}")]
    OnDevice {
        /// The device.
        ordinal: usize,
        /// What failed there.
        error: Box<CudaError>,
    },
}

impl CudaError {
    /// A failed driver call: [`CudaError::OutOfMemory`] for `CUDA_ERROR_OUT_OF_MEMORY`,
    /// else [`CudaError::Driver`] (the same message either way).
    pub fn driver(call: &'static str, error: DriverError) -> CudaError {
        if error.0 == CUresult::CUDA_ERROR_OUT_OF_MEMORY {
            CudaError::OutOfMemory { call, error }
        } else {
            CudaError::Driver { call, error }
        }
    }

    /// This error, said to have happened on device `ordinal` ([`CudaError::OnDevice`]).
    pub fn on_device(self, ordinal: usize) -> CudaError {
        CudaError::OnDevice { ordinal, error: Box::new(self) }
    }
}

/// Why compressions cannot go into one batch.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum BatchError {
    /// A particle index does not fit the 32-bit indices of the kernels.
    #[error("the batch has {0} particles or neighbour slots, more than the kernels' 32-bit indices address")]
    TooLarge(usize),
    /// A particle has more neighbours than the kernels' slot limit.
    #[error(
        "a particle has {0} listed neighbours; the GPU kernels hold at most 56 (BDEM_MAX_SLOTS = 64, less 8 of room)"
    )]
    TooManyNeighbours(usize),
}

fn not_found(library: Library, tried: &[Tried]) -> String {
    let mut s = format!("{library} not found (tried {} places):", tried.len());
    for t in tried {
        let name = t.path.display().to_string();
        if t.why.contains(&name) {
            let _ = write!(s, "\n  {}", t.why);
        } else {
            let _ = write!(s, "\n  {name}: {}", t.why);
        }
    }
    if library == Library::Nvrtc {
        let _ = write!(s, "\n({NVRTC_INSTALL_HINT})");
    }
    s
}

fn unexpected_soname(library: Library, path: &std::path::Path) -> String {
    match library {
        Library::Nvrtc => format!(
            "{} was loaded, but cudarc does not find it under the names it looks for \
             (libnvrtc.so, libnvrtc.so.13, libnvrtc.so.12, ...); its soname is unexpected",
            path.display()
        ),
        Library::Driver => {
            format!("{} was loaded, but cudarc does not find it as libcuda.so / libcuda.so.1", path.display())
        }
    }
}

fn list_attempts(attempts: &[(String, CudaError)]) -> String {
    attempts.iter().map(|(arch, e)| format!("{arch}: {e}")).collect::<Vec<_>>().join("\n")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The messages are the ones the CLI printed when these errors were strings.
    #[test]
    fn messages_are_the_old_strings() {
        let tried = vec![
            Tried { path: "libcuda.so.1".into(), why: "libcuda.so.1: cannot open shared object file".into() },
            Tried { path: "/usr/lib64/libcuda.so".into(), why: "wrong ELF class".into() },
        ];
        assert_eq!(
            CudaError::LibraryNotFound { library: Library::Driver, tried: tried.clone() }.to_string(),
            "the CUDA driver (libcuda.so.1) not found (tried 2 places):\n  libcuda.so.1: cannot open shared object \
             file\n  /usr/lib64/libcuda.so: wrong ELF class"
        );
        let e = CudaError::LibraryNotFound { library: Library::Nvrtc, tried: tried[..1].to_vec() }.to_string();
        assert!(e.starts_with("libnvrtc not found (tried 1 places):\n  libcuda.so.1: cannot"), "{e}");
        assert!(e.ends_with(&format!("\n({NVRTC_INSTALL_HINT})")), "{e}");
        // (a DriverError's text comes from the driver: not formatted here, where there may be none)
        let oom = DriverError(CUresult::CUDA_ERROR_OUT_OF_MEMORY);
        assert!(matches!(CudaError::driver("allocating the batch", oom), CudaError::OutOfMemory { .. }));
        let bad = DriverError(CUresult::CUDA_ERROR_INVALID_VALUE);
        assert!(matches!(CudaError::driver("x", bad), CudaError::Driver { .. }));
        let e = CudaError::NoArchitecture {
            kernels: "bdem_pairs, bdem_gather".into(),
            attempts: vec![
                ("compute_90".into(), CudaError::InvalidArch { arch: "x".into() }),
                ("compute_80".into(), CudaError::PtxNotUtf8),
            ],
        };
        assert_eq!(
            e.to_string(),
            "could not compile bdem_pairs, bdem_gather:\ncompute_90: invalid GPU architecture \"x\" (expected e.g. \
             compute_90, sm_90 or 90)\ncompute_80: NVRTC returned PTX that is not UTF-8"
        );
        assert_eq!(
            CudaError::NoProgress { step: 7 }.on_device(2).to_string(),
            "device 2: a device segment made no progress (compression step 7)"
        );
    }
}
