//! Finding and opening the CUDA libraries (NVRTC, the driver) by full path, so no
//! `LD_LIBRARY_PATH` is needed (the module docs of [`super`], "Loading").

use super::*;

/// The roots of CUDA toolkits: `$CUDA_PATH`, `$CUDA_HOME`, `$CUDA_ROOT`,
/// `$CUDA_TOOLKIT_ROOT_DIR`, `/usr/local/cuda`, then `/usr/local/cuda-*` newest first,
/// then `/opt/cuda`.
pub(super) fn toolkit_roots() -> Vec<PathBuf> {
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
pub(super) fn toolkit_lib_dirs() -> Vec<PathBuf> {
    let mut dirs = Vec::new();
    for root in toolkit_roots() {
        for sub in ["lib64", "targets/x86_64-linux/lib", "targets/sbsa-linux/lib", "lib"] {
            dirs.push(root.join(sub));
        }
    }
    dirs
}

/// `base/lib/python3*/<leaf>` for each `python3*` folder that exists.
pub(super) fn python_dirs_under(base: &Path, leaf: &str) -> Vec<PathBuf> {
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
pub(super) fn site_packages_dirs() -> Vec<PathBuf> {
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
pub(super) fn python_reported_site_dirs() -> Vec<PathBuf> {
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
/// [`CudaError::LibraryNotFound`] with every place tried when none does.
pub(super) fn open_first(
    library: Library,
    candidates: &[PathBuf],
) -> Result<(libloading::Library, PathBuf), CudaError> {
    let mut tried = Vec::new();
    for c in candidates {
        // SAFETY: these are NVIDIA's CUDA libraries, which cudarc would load anyway; their
        // initialisers have no preconditions on our side.
        match unsafe { libloading::Library::new(c) } {
            Ok(lib) => return Ok((lib, c.clone())),
            Err(e) => {
                let why = std::error::Error::source(&e).map(|s| s.to_string()).unwrap_or_else(|| e.to_string());
                tried.push(Tried { path: c.clone(), why })
            }
        }
    }
    Err(CudaError::LibraryNotFound { library, tried })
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
pub(super) fn loaded_library_dirs(prefix: &str) -> Vec<PathBuf> {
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
pub(super) fn open_nvrtc_builtins(version: (i32, i32)) -> Option<(libloading::Library, PathBuf)> {
    let name = format!("libnvrtc-builtins.so.{}.{}", version.0, version.1);
    loaded_library_dirs("libnvrtc.so").into_iter().map(|d| d.join(&name)).filter(|p| p.is_file()).find_map(|p| {
        // SAFETY: NVIDIA's NVRTC builtins library, which NVRTC loads itself when compiling.
        unsafe { libloading::Library::new(&p) }.ok().map(|l| (l, p))
    })
}

static NVRTC: OnceLock<Result<NvrtcInfo, CudaError>> = OnceLock::new();

/// Finds and loads NVRTC once per process (see the module documentation); `Err` says
/// where it looked and how to install it ([`CudaError::LibraryNotFound`]).
pub fn nvrtc() -> Result<&'static NvrtcInfo, CudaError> {
    NVRTC.get_or_init(load_nvrtc).as_ref().map_err(Clone::clone)
}

pub(super) fn load_nvrtc() -> Result<NvrtcInfo, CudaError> {
    let (lib, library) = open_first(Library::Nvrtc, &nvrtc_search_paths())?;
    guarded("loading NVRTC", || {
        // SAFETY: only dlopen()s cudarc's candidate names.
        if !unsafe { cudarc::nvrtc::sys::is_culib_present() } {
            return Err(CudaError::UnexpectedSoname { library: Library::Nvrtc, path: library.clone() });
        }
        let (mut major, mut minor): (c_int, c_int) = (0, 0);
        // SAFETY: two valid out-pointers.
        let r = unsafe { cudarc::nvrtc::sys::nvrtcVersion(&mut major, &mut minor) };
        if r != cudarc::nvrtc::sys::nvrtcResult::NVRTC_SUCCESS {
            return Err(CudaError::Nvrtc { call: "nvrtcVersion", code: r, message: format!("{r:?}") });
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
