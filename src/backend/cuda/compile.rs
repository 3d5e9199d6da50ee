//! NVRTC compilation of the kernels and the PTX disk cache.

use super::*;

/// `-arch=...` from `"compute_90"`, `"sm_90"` or `"90"`.
pub(super) fn arch_option(arch: &str) -> Result<String, CudaError> {
    let a = arch.trim();
    let ok = |digits: &str| !digits.is_empty() && digits.chars().all(|c| c.is_ascii_alphanumeric());
    if let Some(d) = a.strip_prefix("compute_").or_else(|| a.strip_prefix("sm_")) {
        if ok(d) {
            return Ok(format!("-arch={a}"));
        }
    } else if ok(a) && a.chars().next().is_some_and(|c| c.is_ascii_digit()) {
        return Ok(format!("-arch=compute_{a}"));
    }
    Err(CudaError::InvalidArch { arch: arch.to_string() })
}

/// Compiles CUDA C++ source `src` to PTX for `arch` (`"compute_80"`, `"sm_90"`, `"90"`)
/// with NVRTC, the kernel headers [`HEADERS`] available to `#include`, and the options
/// [`NVRTC_OPTIONS`] (`--fmad=false`, `--std=c++14`, ...).
///
/// Warnings are failures: [`CudaError::Compile`] when NVRTC fails,
/// [`CudaError::CompileWarnings`] when its log contains "warning"; both carry the log.
/// `Err` as well when NVRTC cannot be loaded. No cache: see [`compile_ptx_cached`].
pub fn compile_ptx(src: &str, arch: &str) -> Result<String, CudaError> {
    compile_ptx_with_headers(src, arch, HEADERS)
}

/// [`compile_ptx`] with the headers given as (include name, source) instead of [`HEADERS`].
pub fn compile_ptx_with_headers(src: &str, arch: &str, headers: &[(&str, &str)]) -> Result<String, CudaError> {
    compile_ptx_with_defines(src, arch, headers, &kernel_defines()?)
}

/// [`compile_ptx_with_headers`] with the `-D` options `defines` (parsed from
/// [`ENV_KERNEL_DEFINES`] by the caller).
pub(super) fn compile_ptx_with_defines(
    src: &str,
    arch: &str,
    headers: &[(&str, &str)],
    defines: &[String],
) -> Result<String, CudaError> {
    let arch_opt = arch_option(arch)?;
    nvrtc()?;
    let mut options: Vec<String> = NVRTC_OPTIONS.iter().map(|s| s.to_string()).collect();
    options.push(arch_opt);
    options.extend_from_slice(defines);
    guarded("NVRTC compilation", || nvrtc_compile(src, headers, &options))
}

/// Releases an NVRTC program on every path out of [`nvrtc_compile`].
pub(super) struct Program(cudarc::nvrtc::sys::nvrtcProgram);

impl Drop for Program {
    fn drop(&mut self) {
        // SAFETY: a program made by nvrtcCreateProgram, destroyed once.
        unsafe {
            cudarc::nvrtc::sys::nvrtcDestroyProgram(&mut self.0);
        }
    }
}

/// NVRTC's text for result code `r`.
pub(super) fn nvrtc_error(r: cudarc::nvrtc::sys::nvrtcResult) -> String {
    // SAFETY: nvrtcGetErrorString returns a static NUL-terminated string (or null).
    let p = unsafe { cudarc::nvrtc::sys::nvrtcGetErrorString(r) };
    if p.is_null() {
        format!("{r:?}")
    } else {
        // SAFETY: non-null, NUL-terminated, static.
        unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned()
    }
}

/// A failed NVRTC call `call` with result `code`.
fn nvrtc_call(call: &'static str, code: cudarc::nvrtc::sys::nvrtcResult) -> CudaError {
    CudaError::Nvrtc { call, code, message: nvrtc_error(code) }
}

pub(super) fn nvrtc_compile(src: &str, headers: &[(&str, &str)], options: &[String]) -> Result<String, CudaError> {
    use cudarc::nvrtc::sys::{self, nvrtcResult::NVRTC_SUCCESS};
    let cstr = |s: &str, what: &'static str| CString::new(s).map_err(|_| CudaError::NulByte { what });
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
        return Err(nvrtc_call("nvrtcCreateProgram", r));
    }
    let guard = Program(prog);
    // SAFETY: a valid program and `opt_p.len()` valid option strings.
    let r = unsafe { sys::nvrtcCompileProgram(guard.0, opt_p.len() as c_int, opt_p.as_ptr()) };
    let log = program_log(guard.0);
    let opts = options.join(" ");
    if r != NVRTC_SUCCESS {
        return Err(CudaError::Compile { code: r, message: nvrtc_error(r), options: opts, log });
    }
    if log.to_ascii_lowercase().contains("warning") {
        return Err(CudaError::CompileWarnings { options: opts, log });
    }
    let mut size = 0usize;
    // SAFETY: valid program, valid out-pointer.
    let r = unsafe { sys::nvrtcGetPTXSize(guard.0, &mut size) };
    if r != NVRTC_SUCCESS {
        return Err(nvrtc_call("nvrtcGetPTXSize", r));
    }
    let mut buf = vec![0u8; size.max(1)];
    // SAFETY: `buf` has room for the `size` bytes NVRTC reported.
    let r = unsafe { sys::nvrtcGetPTX(guard.0, buf.as_mut_ptr() as *mut c_char) };
    if r != NVRTC_SUCCESS {
        return Err(nvrtc_call("nvrtcGetPTX", r));
    }
    while buf.last() == Some(&0) {
        buf.pop();
    }
    String::from_utf8(buf).map_err(|_| CudaError::PtxNotUtf8)
}

/// The compilation log of `prog` (empty when there is none).
pub(super) fn program_log(prog: cudarc::nvrtc::sys::nvrtcProgram) -> String {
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
pub fn compile_ptx_cached(src: &str, arch: &str) -> Result<String, CudaError> {
    compile_ptx_cached_in(ptx_cache_dir().as_deref(), src, arch)
}

/// [`compile_ptx_cached`] with the cache in `dir` (`None`: no cache). A malformed
/// [`ENV_KERNEL_DEFINES`] is an error before the cache is looked at.
pub fn compile_ptx_cached_in(dir: Option<&Path>, src: &str, arch: &str) -> Result<String, CudaError> {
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
