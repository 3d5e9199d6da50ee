//! The CUDA backend: NVRTC compilation, a PTX disk cache and the law kernel on device 0.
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

use super::{KernelPairOutcome, PairInput};
use crate::law::{ContactParams, PairState};
use cudarc::driver::{CudaContext, CudaFunction, CudaStream, DeviceRepr, LaunchConfig, PushKernelArg, ValidAsZeroBits};
use sha2::{Digest, Sha256};
use std::ffi::{c_char, c_int, CStr, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, OnceLock};

/// Source of `kernels/law.cuh`, the law as a device function, embedded at build time.
pub const LAW_HEADER: &str = include_str!("../../kernels/law.cuh");

/// Source of `kernels/law_eval.cu`, the kernel `law_eval_f64` (one thread per pair).
pub const LAW_EVAL_SOURCE: &str = include_str!("../../kernels/law_eval.cu");

/// Source of `kernels/batch.cuh`, the structs of the step pipeline.
pub const BATCH_HEADER: &str = include_str!("../../kernels/batch.cuh");
/// Source of `kernels/integrate.cuh`, velocity Verlet.
pub const INTEGRATE_HEADER: &str = include_str!("../../kernels/integrate.cuh");
/// Source of `kernels/reduce.cuh`, the record reduction and the early stop.
pub const REDUCE_HEADER: &str = include_str!("../../kernels/reduce.cuh");
/// Source of `kernels/grid_sort.cuh`, binning and counting sort.
pub const GRID_SORT_HEADER: &str = include_str!("../../kernels/grid_sort.cuh");
/// Source of `kernels/neighbor_list.cuh`, the list rebuild with history.
pub const NEIGHBOR_LIST_HEADER: &str = include_str!("../../kernels/neighbor_list.cuh");
/// Source of `kernels/step.cu`, the kernel `bdem_step` (forces, gather, integration).
pub const STEP_SOURCE: &str = include_str!("../../kernels/step.cu");
/// Source of `kernels/maintain.cu`, the kernel `bdem_maintain` (records, stop, rebuild).
pub const MAINTAIN_SOURCE: &str = include_str!("../../kernels/maintain.cu");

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
/// variable, the offending entry and what is allowed ([`KERNEL_TUNING_MACROS`]).
pub fn parse_kernel_defines(text: &str) -> Result<Vec<String>, String> {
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
                let allowed: Vec<String> =
                    KERNEL_TUNING_MACROS.iter().map(|(n, lo, hi)| format!("{n}={lo}..{hi}")).collect();
                Err(format!(
                    "{ENV_KERNEL_DEFINES}: entry {d:?} is not allowed: expected NAME=VALUE, one of {}",
                    allowed.join(", ")
                ))
            }
        })
        .collect()
}

/// The `-D` options of [`ENV_KERNEL_DEFINES`] as set in this process (see
/// [`parse_kernel_defines`]).
pub fn kernel_defines() -> Result<Vec<String>, String> {
    parse_kernel_defines(&std::env::var(ENV_KERNEL_DEFINES).unwrap_or_default())
}

/// Environment variable naming the NVRTC library file to use (tried first).
pub const ENV_NVRTC_LIB: &str = "BDEM_NVRTC_LIB";

/// Environment variable naming the CUDA driver library file to use (tried first).
pub const ENV_DRIVER_LIB: &str = "BDEM_CUDA_DRIVER_LIB";

/// The hint printed when NVRTC cannot be found.
pub const NVRTC_INSTALL_HINT: &str =
    "install the CUDA toolkit, or `pip install nvidia-cuda-nvrtc-cu12`, or set BDEM_NVRTC_LIB to libnvrtc.so.*";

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

/// Runs `f`, turning a panic (of cudarc) into an `Err` that names `what`.
fn guarded<T>(what: &str, f: impl FnOnce() -> Result<T, String>) -> Result<T, String> {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(r) => r,
        Err(payload) => {
            let msg = payload
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| payload.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_else(|| "unknown panic".to_string());
            Err(format!("{what}: cudarc panicked: {msg}"))
        }
    }
}

// ---------------------------------------------------------------------------------------
// Finding and opening the libraries
// ---------------------------------------------------------------------------------------

/// The roots of CUDA toolkits: `$CUDA_PATH`, `$CUDA_HOME`, `$CUDA_ROOT`,
/// `$CUDA_TOOLKIT_ROOT_DIR`, `/usr/local/cuda`, then `/usr/local/cuda-*` newest first,
/// then `/opt/cuda`.
fn toolkit_roots() -> Vec<PathBuf> {
    let mut roots: Vec<PathBuf> = ["CUDA_PATH", "CUDA_HOME", "CUDA_ROOT", "CUDA_TOOLKIT_ROOT_DIR"]
        .iter()
        .filter_map(std::env::var_os)
        .filter(|v| !v.is_empty())
        .map(PathBuf::from)
        .collect();
    roots.push(PathBuf::from("/usr/local/cuda"));
    let mut versioned: Vec<(Vec<u32>, PathBuf)> = std::fs::read_dir("/usr/local")
        .into_iter()
        .flatten()
        .flatten()
        .filter_map(|e| {
            let name = e.file_name().into_string().ok()?;
            let ver = name.strip_prefix("cuda-")?;
            let key = ver.split('.').map(|p| p.parse::<u32>().unwrap_or(0)).collect();
            Some((key, e.path()))
        })
        .collect();
    versioned.sort_by(|a, b| b.0.cmp(&a.0));
    roots.extend(versioned.into_iter().map(|(_, p)| p));
    roots.push(PathBuf::from("/opt/cuda"));
    roots
}

/// The library folders of the CUDA toolkits of [`toolkit_roots`].
fn toolkit_lib_dirs() -> Vec<PathBuf> {
    let mut dirs = Vec::new();
    for root in toolkit_roots() {
        for sub in ["lib64", "targets/x86_64-linux/lib", "targets/sbsa-linux/lib", "lib"] {
            dirs.push(root.join(sub));
        }
    }
    dirs
}

/// `base/lib/python3*/<leaf>` for each `python3*` folder that exists.
fn python_dirs_under(base: &Path, leaf: &str) -> Vec<PathBuf> {
    let lib = base.join("lib");
    let mut out: Vec<PathBuf> = std::fs::read_dir(&lib)
        .into_iter()
        .flatten()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().starts_with("python3"))
        .map(|e| e.path().join(leaf))
        .filter(|p| p.is_dir())
        .collect();
    out.sort();
    out.reverse();
    out
}

/// Python `site-packages` folders where pip may have put NVIDIA's wheels: the active
/// virtual or conda environment, the user's, pyenv's, the system's; and, if none of those
/// holds an `nvidia` package, what `python3` itself reports.
fn site_packages_dirs() -> Vec<PathBuf> {
    let mut dirs = Vec::new();
    for var in ["VIRTUAL_ENV", "CONDA_PREFIX"] {
        if let Some(v) = std::env::var_os(var).filter(|v| !v.is_empty()) {
            dirs.extend(python_dirs_under(Path::new(&v), "site-packages"));
        }
    }
    let home = std::env::var_os("HOME").filter(|v| !v.is_empty()).map(PathBuf::from);
    if let Some(home) = &home {
        dirs.extend(python_dirs_under(&home.join(".local"), "site-packages"));
    }
    let pyenv_root = std::env::var_os("PYENV_ROOT")
        .filter(|v| !v.is_empty())
        .map(PathBuf::from)
        .or_else(|| home.as_ref().map(|h| h.join(".pyenv")));
    if let Some(root) = pyenv_root {
        let mut versions: Vec<PathBuf> =
            std::fs::read_dir(root.join("versions")).into_iter().flatten().flatten().map(|e| e.path()).collect();
        versions.sort();
        versions.reverse();
        for v in versions {
            dirs.extend(python_dirs_under(&v, "site-packages"));
        }
    }
    for base in ["/usr/local", "/usr", "/opt/conda"] {
        dirs.extend(python_dirs_under(Path::new(base), "site-packages"));
        dirs.extend(python_dirs_under(Path::new(base), "dist-packages"));
    }
    dirs.push(PathBuf::from("/usr/lib/python3/dist-packages"));
    if !dirs.iter().any(|d| d.join("nvidia").is_dir()) {
        dirs.extend(python_reported_site_dirs());
    }
    dirs
}

/// The site folders `python3` reports (empty when there is no `python3`).
fn python_reported_site_dirs() -> Vec<PathBuf> {
    let script = "import site,sys\nd=list(getattr(site,'getsitepackages',lambda:[])())\n\
                  d.append(site.getusersitepackages())\nd.extend(p for p in sys.path if p)\nprint('\\n'.join(d))";
    std::process::Command::new("python3")
        .args(["-c", script])
        .stdin(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| {
            String::from_utf8_lossy(&o.stdout)
                .lines()
                .map(PathBuf::from)
                .filter(|p| p.join("nvidia").is_dir())
                .collect()
        })
        .unwrap_or_default()
}

/// What to try, in order, to open NVRTC: `$BDEM_NVRTC_LIB`; the bare sonames
/// `libnvrtc.so.13`, `libnvrtc.so.12`, `libnvrtc.so` (found through `LD_LIBRARY_PATH` and
/// the linker cache); then those files in the CUDA toolkit folders, the system library
/// folders and pip's `nvidia/{cu13,cuda_nvrtc,cu12}/lib`. Only files that exist are listed
/// after the bare names.
pub fn nvrtc_search_paths() -> Vec<PathBuf> {
    const NAMES: [&str; 4] = ["libnvrtc.so.13", "libnvrtc.so.12", "libnvrtc.so", "libnvrtc.so.11"];
    let mut out: Vec<PathBuf> = Vec::new();
    if let Some(p) = std::env::var_os(ENV_NVRTC_LIB).filter(|v| !v.is_empty()) {
        out.push(PathBuf::from(p));
    }
    out.extend(NAMES[..3].iter().map(PathBuf::from));
    let mut dirs = toolkit_lib_dirs();
    dirs.extend(["/usr/lib/x86_64-linux-gnu", "/usr/lib64", "/usr/lib/aarch64-linux-gnu"].map(PathBuf::from));
    for site in site_packages_dirs() {
        for sub in ["nvidia/cu13/lib", "nvidia/cuda_nvrtc/lib", "nvidia/cu12/lib"] {
            dirs.push(site.join(sub));
        }
    }
    for dir in dirs {
        for name in NAMES {
            let p = dir.join(name);
            if p.is_file() && !out.contains(&p) {
                out.push(p);
            }
        }
    }
    out
}

/// What to try, in order, to open the CUDA driver: `$BDEM_CUDA_DRIVER_LIB`; the bare
/// soname `libcuda.so.1`; then `libcuda.so.1` / `libcuda.so` in the system library
/// folders, the container folders `/usr/local/nvidia/lib*`, WSL's `/usr/lib/wsl/lib` and
/// the toolkits' `compat` folders (never the link-time `stubs`). Only files that exist are
/// listed after the bare name.
pub fn driver_search_paths() -> Vec<PathBuf> {
    let mut out: Vec<PathBuf> = Vec::new();
    if let Some(p) = std::env::var_os(ENV_DRIVER_LIB).filter(|v| !v.is_empty()) {
        out.push(PathBuf::from(p));
    }
    out.push(PathBuf::from("libcuda.so.1"));
    let mut dirs: Vec<PathBuf> = [
        "/usr/lib/x86_64-linux-gnu",
        "/usr/lib64",
        "/usr/lib",
        "/usr/lib/aarch64-linux-gnu",
        "/usr/local/nvidia/lib64",
        "/usr/local/nvidia/lib",
        "/usr/lib/wsl/lib",
    ]
    .map(PathBuf::from)
    .to_vec();
    dirs.extend(toolkit_roots().into_iter().map(|r| r.join("compat")));
    for dir in dirs {
        for name in ["libcuda.so.1", "libcuda.so"] {
            let p = dir.join(name);
            if p.is_file() && !out.contains(&p) {
                out.push(p);
            }
        }
    }
    out
}

/// Opens the first of `candidates` that loads; keeps it loaded for the whole process.
fn open_first(what: &str, candidates: &[PathBuf]) -> Result<(libloading::Library, PathBuf), String> {
    let mut tried = Vec::new();
    for c in candidates {
        // SAFETY: these are NVIDIA's CUDA libraries, which cudarc would load anyway; their
        // initialisers have no preconditions on our side.
        match unsafe { libloading::Library::new(c) } {
            Ok(lib) => return Ok((lib, c.clone())),
            Err(e) => {
                let why = std::error::Error::source(&e).map(|s| s.to_string()).unwrap_or_else(|| e.to_string());
                let name = c.display().to_string();
                tried.push(if why.contains(&name) { format!("  {why}") } else { format!("  {name}: {why}") })
            }
        }
    }
    Err(format!("{what} not found (tried {} places):\n{}", tried.len(), tried.join("\n")))
}

/// The NVRTC library this process uses.
#[derive(Debug)]
pub struct NvrtcInfo {
    /// The file (or bare soname) that was opened.
    pub library: PathBuf,
    /// NVRTC's version (major, minor), e.g. (12, 9).
    pub version: (i32, i32),
    /// `libnvrtc-builtins.so.MAJOR.MINOR` opened from the folder of the loaded NVRTC, if
    /// found there (NVRTC 13 looks for it by bare name only).
    pub builtins: Option<PathBuf>,
    _libs: Vec<libloading::Library>,
}

/// The folders of the loaded shared objects whose file name starts with `prefix`, from
/// `/proc/self/maps` (real paths, symbolic links resolved).
fn loaded_library_dirs(prefix: &str) -> Vec<PathBuf> {
    let maps = std::fs::read_to_string("/proc/self/maps").unwrap_or_default();
    let mut dirs: Vec<PathBuf> = Vec::new();
    for line in maps.lines() {
        let Some(i) = line.find('/') else { continue };
        let path = Path::new(line[i..].trim_end());
        let matches = path.file_name().and_then(|n| n.to_str()).is_some_and(|n| n.starts_with(prefix));
        if let (true, Some(dir)) = (matches, path.parent()) {
            if !dirs.iter().any(|d| d == dir) {
                dirs.push(dir.to_path_buf());
            }
        }
    }
    dirs
}

/// Opens `libnvrtc-builtins.so.MAJOR.MINOR` from the folder of the loaded NVRTC, so that
/// NVRTC's own `dlopen` of that bare name finds it without `LD_LIBRARY_PATH`.
fn open_nvrtc_builtins(version: (i32, i32)) -> Option<(libloading::Library, PathBuf)> {
    let name = format!("libnvrtc-builtins.so.{}.{}", version.0, version.1);
    loaded_library_dirs("libnvrtc.so").into_iter().map(|d| d.join(&name)).filter(|p| p.is_file()).find_map(|p| {
        // SAFETY: NVIDIA's NVRTC builtins library, which NVRTC loads itself when compiling.
        unsafe { libloading::Library::new(&p) }.ok().map(|l| (l, p))
    })
}

static NVRTC: OnceLock<Result<NvrtcInfo, String>> = OnceLock::new();

/// Finds and loads NVRTC once per process (see the module documentation); `Err` says
/// where it looked and how to install it.
pub fn nvrtc() -> Result<&'static NvrtcInfo, String> {
    NVRTC.get_or_init(load_nvrtc).as_ref().map_err(Clone::clone)
}

fn load_nvrtc() -> Result<NvrtcInfo, String> {
    let (lib, library) =
        open_first("libnvrtc", &nvrtc_search_paths()).map_err(|e| format!("{e}\n({NVRTC_INSTALL_HINT})"))?;
    guarded("loading NVRTC", || {
        // SAFETY: only dlopen()s cudarc's candidate names.
        if !unsafe { cudarc::nvrtc::sys::is_culib_present() } {
            return Err(format!(
                "{} was loaded, but cudarc does not find it under the names it looks for \
                 (libnvrtc.so, libnvrtc.so.13, libnvrtc.so.12, ...); its soname is unexpected",
                library.display()
            ));
        }
        let (mut major, mut minor): (c_int, c_int) = (0, 0);
        // SAFETY: two valid out-pointers.
        let r = unsafe { cudarc::nvrtc::sys::nvrtcVersion(&mut major, &mut minor) };
        if r != cudarc::nvrtc::sys::nvrtcResult::NVRTC_SUCCESS {
            return Err(format!("nvrtcVersion failed: {r:?}"));
        }
        let version = (major, minor);
        let mut libs = vec![lib];
        let builtins = open_nvrtc_builtins(version).map(|(l, p)| {
            libs.push(l);
            p
        });
        Ok(NvrtcInfo { library: library.clone(), version, builtins, _libs: libs })
    })
}

// ---------------------------------------------------------------------------------------
// NVRTC compilation
// ---------------------------------------------------------------------------------------

/// `-arch=...` from `"compute_90"`, `"sm_90"` or `"90"`.
fn arch_option(arch: &str) -> Result<String, String> {
    let a = arch.trim();
    let ok = |digits: &str| !digits.is_empty() && digits.chars().all(|c| c.is_ascii_alphanumeric());
    if let Some(d) = a.strip_prefix("compute_").or_else(|| a.strip_prefix("sm_")) {
        if ok(d) {
            return Ok(format!("-arch={a}"));
        }
    } else if ok(a) && a.chars().next().is_some_and(|c| c.is_ascii_digit()) {
        return Ok(format!("-arch=compute_{a}"));
    }
    Err(format!("invalid GPU architecture {arch:?} (expected e.g. compute_90, sm_90 or 90)"))
}

/// Compiles CUDA C++ source `src` to PTX for `arch` (`"compute_80"`, `"sm_90"`, `"90"`)
/// with NVRTC, the kernel headers [`HEADERS`] available to `#include`, and the options
/// [`NVRTC_OPTIONS`] (`--fmad=false`, `--std=c++14`, ...).
///
/// Warnings are failures: `Err` when NVRTC fails or when its log contains "warning"; the
/// error carries the log. `Err` as well when NVRTC cannot be loaded. No cache: see
/// [`compile_ptx_cached`].
pub fn compile_ptx(src: &str, arch: &str) -> Result<String, String> {
    compile_ptx_with_headers(src, arch, HEADERS)
}

/// [`compile_ptx`] with the headers given as (include name, source) instead of [`HEADERS`].
pub fn compile_ptx_with_headers(src: &str, arch: &str, headers: &[(&str, &str)]) -> Result<String, String> {
    compile_ptx_with_defines(src, arch, headers, &kernel_defines()?)
}

/// [`compile_ptx_with_headers`] with the `-D` options `defines` (parsed from
/// [`ENV_KERNEL_DEFINES`] by the caller).
fn compile_ptx_with_defines(
    src: &str,
    arch: &str,
    headers: &[(&str, &str)],
    defines: &[String],
) -> Result<String, String> {
    let arch_opt = arch_option(arch)?;
    nvrtc()?;
    let mut options: Vec<String> = NVRTC_OPTIONS.iter().map(|s| s.to_string()).collect();
    options.push(arch_opt);
    options.extend_from_slice(defines);
    guarded("NVRTC compilation", || nvrtc_compile(src, headers, &options))
}

/// Releases an NVRTC program on every path out of [`nvrtc_compile`].
struct Program(cudarc::nvrtc::sys::nvrtcProgram);

impl Drop for Program {
    fn drop(&mut self) {
        // SAFETY: a program made by nvrtcCreateProgram, destroyed once.
        unsafe {
            cudarc::nvrtc::sys::nvrtcDestroyProgram(&mut self.0);
        }
    }
}

fn nvrtc_error(r: cudarc::nvrtc::sys::nvrtcResult) -> String {
    // SAFETY: nvrtcGetErrorString returns a static NUL-terminated string (or null).
    let p = unsafe { cudarc::nvrtc::sys::nvrtcGetErrorString(r) };
    if p.is_null() {
        format!("{r:?}")
    } else {
        // SAFETY: non-null, NUL-terminated, static.
        unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned()
    }
}

fn nvrtc_compile(src: &str, headers: &[(&str, &str)], options: &[String]) -> Result<String, String> {
    use cudarc::nvrtc::sys::{self, nvrtcResult::NVRTC_SUCCESS};
    let cstr = |s: &str, what: &str| CString::new(s).map_err(|_| format!("{what} contains a NUL byte"));
    let src_c = cstr(src, "kernel source")?;
    let name_c = cstr("bdem_kernel.cu", "program name")?;
    let hdr_src: Vec<CString> = headers.iter().map(|(_, s)| cstr(s, "header")).collect::<Result<_, _>>()?;
    let hdr_name: Vec<CString> = headers.iter().map(|(n, _)| cstr(n, "header name")).collect::<Result<_, _>>()?;
    let hdr_src_p: Vec<*const c_char> = hdr_src.iter().map(|s| s.as_ptr()).collect();
    let hdr_name_p: Vec<*const c_char> = hdr_name.iter().map(|s| s.as_ptr()).collect();
    let opt_c: Vec<CString> = options.iter().map(|o| cstr(o, "option")).collect::<Result<_, _>>()?;
    let opt_p: Vec<*const c_char> = opt_c.iter().map(|s| s.as_ptr()).collect();

    let mut prog: sys::nvrtcProgram = std::ptr::null_mut();
    // SAFETY: all strings are NUL-terminated and outlive the program (they live until the
    // end of this function, the program is destroyed when `_guard` drops, before them
    // being declared earlier); the header arrays have `headers.len()` entries each.
    let r = unsafe {
        sys::nvrtcCreateProgram(
            &mut prog,
            src_c.as_ptr(),
            name_c.as_ptr(),
            headers.len() as c_int,
            hdr_src_p.as_ptr(),
            hdr_name_p.as_ptr(),
        )
    };
    if r != NVRTC_SUCCESS {
        return Err(format!("nvrtcCreateProgram failed: {}", nvrtc_error(r)));
    }
    let guard = Program(prog);
    // SAFETY: a valid program and `opt_p.len()` valid option strings.
    let r = unsafe { sys::nvrtcCompileProgram(guard.0, opt_p.len() as c_int, opt_p.as_ptr()) };
    let log = program_log(guard.0);
    let opts = options.join(" ");
    if r != NVRTC_SUCCESS {
        return Err(format!("NVRTC failed ({}) with options `{opts}`:\n{log}", nvrtc_error(r)));
    }
    if log.to_ascii_lowercase().contains("warning") {
        return Err(format!("NVRTC warnings (treated as errors) with options `{opts}`:\n{log}"));
    }
    let mut size = 0usize;
    // SAFETY: valid program, valid out-pointer.
    let r = unsafe { sys::nvrtcGetPTXSize(guard.0, &mut size) };
    if r != NVRTC_SUCCESS {
        return Err(format!("nvrtcGetPTXSize failed: {}", nvrtc_error(r)));
    }
    let mut buf = vec![0u8; size.max(1)];
    // SAFETY: `buf` has room for the `size` bytes NVRTC reported.
    let r = unsafe { sys::nvrtcGetPTX(guard.0, buf.as_mut_ptr() as *mut c_char) };
    if r != NVRTC_SUCCESS {
        return Err(format!("nvrtcGetPTX failed: {}", nvrtc_error(r)));
    }
    while buf.last() == Some(&0) {
        buf.pop();
    }
    String::from_utf8(buf).map_err(|_| "NVRTC returned PTX that is not UTF-8".to_string())
}

/// The compilation log of `prog` (empty when there is none).
fn program_log(prog: cudarc::nvrtc::sys::nvrtcProgram) -> String {
    use cudarc::nvrtc::sys::{self, nvrtcResult::NVRTC_SUCCESS};
    let mut size = 0usize;
    // SAFETY: valid program, valid out-pointer.
    if unsafe { sys::nvrtcGetProgramLogSize(prog, &mut size) } != NVRTC_SUCCESS || size == 0 {
        return String::new();
    }
    let mut buf = vec![0u8; size];
    // SAFETY: `buf` has room for the `size` bytes NVRTC reported.
    if unsafe { sys::nvrtcGetProgramLog(prog, buf.as_mut_ptr() as *mut c_char) } != NVRTC_SUCCESS {
        return String::new();
    }
    while buf.last() == Some(&0) {
        buf.pop();
    }
    String::from_utf8_lossy(&buf).trim().to_string()
}

// ---------------------------------------------------------------------------------------
// PTX disk cache
// ---------------------------------------------------------------------------------------

/// The PTX cache folder: `$XDG_CACHE_HOME/bdem/ptx` when `XDG_CACHE_HOME` is an absolute
/// path, else `~/.cache/bdem/ptx`; `None` when neither can be formed (then nothing is
/// cached).
pub fn ptx_cache_dir() -> Option<PathBuf> {
    if let Some(x) = std::env::var_os("XDG_CACHE_HOME").map(PathBuf::from).filter(|p| p.is_absolute()) {
        return Some(x.join("bdem").join("ptx"));
    }
    std::env::var_os("HOME").filter(|h| !h.is_empty()).map(|h| PathBuf::from(h).join(".cache").join("bdem").join("ptx"))
}

/// Cache key: hex sha256 of the source, the headers, the architecture, the options, the
/// tuning macros `defines` (the `-D` options of [`ENV_KERNEL_DEFINES`]) and the NVRTC
/// version (major, minor).
pub fn ptx_cache_key(src: &str, arch: &str, defines: &[String], nvrtc_version: (i32, i32)) -> String {
    let mut h = Sha256::new();
    let mut field = |b: &[u8]| {
        h.update((b.len() as u64).to_le_bytes());
        h.update(b);
    };
    field(b"bdem-ptx-v1");
    field(src.as_bytes());
    for (name, text) in HEADERS {
        field(name.as_bytes());
        field(text.as_bytes());
    }
    field(arch.as_bytes());
    field(NVRTC_OPTIONS.join(" ").as_bytes());
    field(defines.join(" ").as_bytes());
    field(format!("{}.{}", nvrtc_version.0, nvrtc_version.1).as_bytes());
    h.finalize().iter().map(|b| format!("{b:02x}")).collect()
}

/// [`compile_ptx`] through the disk cache of [`ptx_cache_dir`]: a hit returns the stored
/// PTX, a miss compiles and stores it (written to a temporary file in the same folder,
/// then renamed, so readers never see a partial file). A cache that cannot be read or
/// written is skipped, never an error.
pub fn compile_ptx_cached(src: &str, arch: &str) -> Result<String, String> {
    compile_ptx_cached_in(ptx_cache_dir().as_deref(), src, arch)
}

/// [`compile_ptx_cached`] with the cache in `dir` (`None`: no cache). A malformed
/// [`ENV_KERNEL_DEFINES`] is an error before the cache is looked at.
pub fn compile_ptx_cached_in(dir: Option<&Path>, src: &str, arch: &str) -> Result<String, String> {
    let version = nvrtc()?.version;
    let defines = kernel_defines()?;
    let path = dir.map(|d| d.join(format!("{}.ptx", ptx_cache_key(src, arch, &defines, version))));
    if let Some(p) = &path {
        if let Ok(ptx) = std::fs::read_to_string(p) {
            if ptx.contains(".version") && ptx.contains(".target") {
                return Ok(ptx);
            }
        }
    }
    let ptx = compile_ptx_with_defines(src, arch, HEADERS, &defines)?;
    if let Some(p) = &path {
        // A cache that cannot be written only costs the next compile.
        let _ = p.parent().map(std::fs::create_dir_all);
        let _ = crate::output::write_atomic(p, ptx.as_bytes());
    }
    Ok(ptx)
}

// ---------------------------------------------------------------------------------------
// The device
// ---------------------------------------------------------------------------------------

/// What [`device`] (or [`device_on`]) found.
#[derive(Clone, Debug)]
pub struct DeviceInfo {
    /// Device ordinal (0 for [`device`]).
    pub ordinal: usize,
    /// The device's name, e.g. "NVIDIA H100 80GB HBM3".
    pub name: String,
    /// Compute capability (major, minor), e.g. (9, 0).
    pub compute_capability: (i32, i32),
    /// The driver's CUDA version as the driver reports it, e.g. 13000 for 13.0.
    pub driver_version: i32,
    /// The driver library file (or bare soname) that was opened.
    pub driver_library: PathBuf,
}

impl DeviceInfo {
    /// The NVRTC architecture of the device, `compute_XY`.
    pub fn arch(&self) -> String {
        format!("compute_{}{}", self.compute_capability.0, self.compute_capability.1)
    }
}

struct Gpu {
    info: DeviceInfo,
    stream: Arc<CudaStream>,
    // The primary context, retained for the whole process; loads the kernel modules.
    ctx: Arc<CudaContext>,
}

/// The most CUDA devices of one host that bdem addresses (ordinals 0 .. MAX_DEVICES - 1).
pub const MAX_DEVICES: usize = 16;

static DRIVER: OnceLock<Result<(libloading::Library, PathBuf), String>> = OnceLock::new();
static GPUS: [OnceLock<Result<Gpu, String>>; MAX_DEVICES] = [const { OnceLock::new() }; MAX_DEVICES];
static LAW_EVAL: OnceLock<Result<CudaFunction, String>> = OnceLock::new();
static LAUNCH: Mutex<()> = Mutex::new(());

/// The CUDA driver, opened once per process (and checked to be the one cudarc finds).
fn driver() -> Result<&'static PathBuf, String> {
    DRIVER
        .get_or_init(|| {
            let (lib, path) = open_first("the CUDA driver (libcuda.so.1)", &driver_search_paths())?;
            // SAFETY: only dlopen()s cudarc's candidate names.
            let present =
                guarded("looking for the CUDA driver", || Ok(unsafe { cudarc::driver::sys::is_culib_present() }))?;
            if !present {
                return Err(format!(
                    "{} was loaded, but cudarc does not find it as libcuda.so / libcuda.so.1",
                    path.display()
                ));
            }
            Ok((lib, path))
        })
        .as_ref()
        .map(|(_, p)| p)
        .map_err(Clone::clone)
}

fn gpu(ordinal: usize) -> Result<&'static Gpu, String> {
    let slot = GPUS
        .get(ordinal)
        .ok_or_else(|| format!("CUDA device {ordinal}: bdem addresses at most {MAX_DEVICES} devices"))?;
    slot.get_or_init(|| open_gpu(ordinal)).as_ref().map_err(Clone::clone)
}

fn open_gpu(ordinal: usize) -> Result<Gpu, String> {
    let driver_library = driver()?.clone();
    guarded(&format!("opening CUDA device {ordinal}"), || {
        let ctx = CudaContext::new(ordinal).map_err(|e| format!("no usable CUDA device {ordinal}: {e}"))?;
        let name = ctx.name().map_err(|e| format!("cuDeviceGetName: {e}"))?;
        let compute_capability = ctx.compute_capability().map_err(|e| format!("compute capability: {e}"))?;
        let mut driver_version: c_int = 0;
        // SAFETY: a valid out-pointer; the driver is initialised by CudaContext::new.
        let _ = unsafe { cudarc::driver::sys::cuDriverGetVersion(&mut driver_version) };
        let stream = ctx.default_stream();
        let info = DeviceInfo { ordinal, name, compute_capability, driver_version, driver_library };
        Ok(Gpu { info, stream, ctx })
    })
}

/// The number of CUDA devices the driver sees (`cuDeviceGetCount`; `CUDA_VISIBLE_DEVICES`
/// applies); `Err` when there is no CUDA driver.
pub fn device_count() -> Result<usize, String> {
    driver()?;
    guarded("counting CUDA devices", || {
        CudaContext::device_count().map(|n| n.max(0) as usize).map_err(|e| format!("cuDeviceGetCount: {e}"))
    })
}

/// Opens CUDA device 0 once per process and describes it; `Err` when there is no CUDA
/// driver or no usable device (the message says which). Compiles nothing.
pub fn device() -> Result<DeviceInfo, String> {
    device_on(0)
}

/// [`device`] for device `ordinal`.
pub fn device_on(ordinal: usize) -> Result<DeviceInfo, String> {
    gpu(ordinal).map(|g| g.info.clone())
}

/// The architectures to try for a device: its own, then compute_90 and compute_80 (an
/// NVRTC older than the device may not know the newest one; the PTX JIT runs older PTX).
fn arch_fallbacks(info: &DeviceInfo) -> Vec<String> {
    let mut v = vec![info.arch()];
    for a in ["compute_90", "compute_80"] {
        let cc: i32 = a["compute_".len()..].parse().unwrap_or(0);
        if info.compute_capability.0 * 10 + info.compute_capability.1 > cc && !v.iter().any(|x| x == a) {
            v.push(a.to_string());
        }
    }
    v
}

fn law_eval_function() -> Result<&'static CudaFunction, String> {
    LAW_EVAL.get_or_init(|| load_function(LAW_EVAL_SOURCE, LAW_EVAL_KERNEL)).as_ref().map_err(Clone::clone)
}

/// The primary context of device `ordinal` and its description (opened once per process).
pub(crate) fn context_on(ordinal: usize) -> Result<(Arc<CudaContext>, DeviceInfo), String> {
    gpu(ordinal).map(|g| (g.ctx.clone(), g.info.clone()))
}

/// Compiles `src` (PTX cache on disk) for device 0's architecture, or an older one its
/// NVRTC knows, loads it and returns the kernel `name`.
pub(crate) fn load_function(src: &str, name: &str) -> Result<CudaFunction, String> {
    load_function_on(0, src, name)
}

/// [`load_function`] on device `ordinal` (a module is loaded per device).
pub(crate) fn load_function_on(ordinal: usize, src: &str, name: &str) -> Result<CudaFunction, String> {
    load_functions_on(ordinal, src, &[name]).map(|mut f| f.remove(0))
}

/// The kernels `names` of one module compiled from `src` (PTX cache on disk) and loaded
/// once on device `ordinal`, in the order of `names`.
pub(crate) fn load_functions_on(ordinal: usize, src: &str, names: &[&str]) -> Result<Vec<CudaFunction>, String> {
    let g = gpu(ordinal)?;
    let what = names.join(", ");
    let mut errors = Vec::new();
    let mut ptx = None;
    for arch in arch_fallbacks(&g.info) {
        match compile_ptx_cached(src, &arch) {
            Ok(p) => {
                ptx = Some(p);
                break;
            }
            Err(e) => errors.push(format!("{arch}: {e}")),
        }
    }
    let ptx = ptx.ok_or_else(|| format!("could not compile {what}:\n{}", errors.join("\n")))?;
    guarded("loading a kernel", || {
        let module = g.ctx.load_module(cudarc::nvrtc::Ptx::from_src(ptx)).map_err(|e| {
            format!(
                "cuModuleLoadData failed: {e} (CUDA_ERROR_UNSUPPORTED_PTX_VERSION means the NVRTC at {} \
                 is newer than the driver, CUDA {}.{})",
                nvrtc().map(|n| n.library.display().to_string()).unwrap_or_default(),
                g.info.driver_version / 1000,
                (g.info.driver_version % 1000) / 10
            )
        })?;
        names.iter().map(|name| module.load_function(name).map_err(|e| format!("{name} not in module: {e}"))).collect()
    })
}

/// Evaluates the law for every pair on CUDA device 0 with the kernel `law_eval_f64`:
/// the GPU twin of calling [`crate::law::evaluate_pair`] on each pair.
///
/// `inputs[k].param` indexes `params`; `states[k]` is the history of pair k, updated in
/// place (same length as `inputs`). Returns one [`KernelPairOutcome`] per pair. The first
/// call opens the device and compiles the kernel for its architecture (PTX cached on
/// disk, see [`compile_ptx_cached`]). `Err` (never a panic) when there is no CUDA device,
/// NVRTC is missing, the kernel does not compile or load, a launch fails, the lengths
/// differ or a `param` is out of range.
pub fn eval_pairs_gpu(
    params: &[ContactParams],
    inputs: &[PairInput],
    states: &mut [PairState],
) -> Result<Vec<KernelPairOutcome>, String> {
    if inputs.len() != states.len() {
        return Err(format!("{} inputs but {} states", inputs.len(), states.len()));
    }
    if inputs.is_empty() {
        return Ok(Vec::new());
    }
    if params.is_empty() {
        return Err("no contact parameters".to_string());
    }
    if let Some((k, i)) = inputs.iter().enumerate().find(|(_, i)| i.param as usize >= params.len()) {
        return Err(format!("pair {k}: param index {} out of range ({} sets)", i.param, params.len()));
    }
    let n =
        u32::try_from(inputs.len()).ok().filter(|&n| n <= i32::MAX as u32).ok_or("too many pairs for one launch")?;
    let n_params = u32::try_from(params.len()).map_err(|_| "too many parameter sets")?;
    let g = gpu(0)?;
    let func = law_eval_function()?;
    let _lock = LAUNCH.lock().unwrap_or_else(|e| e.into_inner());
    guarded("running the law kernel", || {
        let s = &g.stream;
        let err = |what: &str| {
            let what = what.to_string();
            move |e: cudarc::driver::DriverError| format!("{what}: {e}")
        };
        let params_d = s.clone_htod(params).map_err(err("copying params"))?;
        let inputs_d = s.clone_htod(inputs).map_err(err("copying inputs"))?;
        let mut states_d = s.clone_htod(&*states).map_err(err("copying states"))?;
        let mut out_d = s.alloc_zeros::<KernelPairOutcome>(inputs.len()).map_err(err("allocating outcomes"))?;
        let cfg = LaunchConfig {
            grid_dim: (n.div_ceil(BLOCK_SIZE), 1, 1),
            block_dim: (BLOCK_SIZE, 1, 1),
            shared_mem_bytes: 0,
        };
        let mut launch = s.launch_builder(func);
        launch.arg(&params_d).arg(&n_params).arg(&inputs_d).arg(&mut states_d).arg(&mut out_d).arg(&n);
        // SAFETY: the arguments match `law_eval_f64(const ContactParams*, unsigned, const
        // PairInput*, PairState*, PairOutcome*, unsigned)` in kernels/law_eval.cu, in order
        // and type (the structs are layout-checked); `params_d` has `n_params` elements,
        // the three other buffers `n`, and every `param` was checked < n_params above; the
        // kernel touches element i < n only; the buffers outlive the launch (cudarc's
        // stream events order the frees after the kernel).
        unsafe { launch.launch(cfg) }.map_err(err("launching law_eval_f64"))?;
        s.memcpy_dtoh(&states_d, &mut *states).map_err(err("copying states back"))?;
        let out = s.clone_dtoh(&out_d).map_err(err("copying outcomes back"))?;
        s.synchronize().map_err(err("law_eval_f64 failed"))?;
        Ok(out)
    })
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
            let e = parse_kernel_defines(bad).unwrap_err();
            assert!(e.contains(ENV_KERNEL_DEFINES) && e.contains(bad) && e.contains("BDEM_PAIRS_TWIN=0..1"), "{e}");
        }
    }

    #[test]
    fn eval_rejects_bad_input_without_a_device() {
        let p = [ContactParams { k_r: 1.0, k_a: 1.0, k_t: 1.0, d_crit: 1.0, mu: 0.5, rotation: 0, _pad: 0 }];
        let mut st = [PairState::default()];
        let bad = [PairInput { param: 1, ..Default::default() }];
        assert!(eval_pairs_gpu(&p, &bad, &mut st).unwrap_err().contains("out of range"));
        assert!(eval_pairs_gpu(&p, &[], &mut []).unwrap().is_empty());
        assert!(eval_pairs_gpu(&p, &[PairInput::default(); 2], &mut st).is_err());
    }
}
