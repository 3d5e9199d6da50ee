//! Every kernel of `kernels/` compiles through NVRTC, without errors or warnings, for
//! compute_80 and compute_90, with the options of the backend (`--fmad=false`, ...).
//!
//! Needs NVRTC, not a GPU: `pip install nvidia-cuda-nvrtc-cu12` is enough (the backend
//! finds the library in pip's site-packages). Without NVRTC the test fails when `CI` or
//! `BDEM_REQUIRE_GPU=1` is set and is skipped otherwise.
//!
//! Also checks that the kernels embedded in the binary (`backend::cuda::KERNEL_SOURCES`)
//! are exactly the `.cu` files of the `kernels/` folder, when that folder is found
//! (`$BDEM_KERNELS_DIR`, the crate's folder at build time, or `./kernels`), and that the
//! PTX has no fused multiply-add.

#[path = "common/skip.rs"]
mod skip;

use bdem::backend::cuda::{self, KERNEL_SOURCES, LAW_HEADER, NVRTC_INSTALL_HINT};
use std::path::PathBuf;

/// The reason every NVRTC test gives when it skips.
const NO_NVRTC: &str = "no NVRTC";

const ARCHS: [&str; 2] = ["compute_80", "compute_90"];

fn nvrtc_required() -> bool {
    std::env::var_os("CI").is_some_and(|v| !v.is_empty() && v != "0" && v != "false")
        || std::env::var("BDEM_REQUIRE_GPU").is_ok_and(|v| v == "1")
}

fn kernels_dir() -> Option<PathBuf> {
    let mut c: Vec<PathBuf> = Vec::new();
    if let Some(d) = std::env::var_os("BDEM_KERNELS_DIR") {
        c.push(PathBuf::from(d));
    }
    c.push(PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("kernels"));
    c.push(PathBuf::from("kernels"));
    c.into_iter().find(|d| d.join("law.cuh").is_file())
}

#[test]
fn embedded_kernels_are_the_kernels_folder() {
    let Some(dir) = kernels_dir() else {
        return skip::skip("no kernels/ folder to compare the embedded sources with");
    };
    let on_disk: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".cu"))
        .collect::<std::collections::BTreeSet<_>>()
        .into_iter()
        .collect();
    let embedded: Vec<String> = KERNEL_SOURCES
        .iter()
        .map(|(n, _)| n.to_string())
        .collect::<std::collections::BTreeSet<_>>()
        .into_iter()
        .collect();
    assert_eq!(on_disk, embedded, "kernels/*.cu and backend::cuda::KERNEL_SOURCES differ: add new kernels there");
    for (name, src) in KERNEL_SOURCES {
        let disk = std::fs::read_to_string(dir.join(name)).unwrap();
        assert_eq!(&disk, src, "{name}: the embedded source is stale (rebuild)");
    }
    assert_eq!(
        std::fs::read_to_string(dir.join("law.cuh")).unwrap(),
        LAW_HEADER,
        "law.cuh: the embedded source is stale"
    );
}

#[test]
fn every_kernel_compiles_for_compute_80_and_90_without_warnings() {
    let info = match cuda::nvrtc() {
        Ok(info) => info,
        Err(e) => {
            if nvrtc_required() {
                panic!("libnvrtc not found, and CI / BDEM_REQUIRE_GPU requires it: {NVRTC_INSTALL_HINT}\n{e}");
            }
            println!("libnvrtc not found ({NVRTC_INSTALL_HINT}): {e}");
            return skip::skip(NO_NVRTC);
        }
    };
    println!(
        "NVRTC {}.{} from {} (builtins: {})",
        info.version.0,
        info.version.1,
        info.library.display(),
        info.builtins.as_ref().map_or("not preloaded".to_string(), |p| p.display().to_string())
    );
    let mut failures = Vec::new();
    for (name, src) in KERNEL_SOURCES {
        for arch in ARCHS {
            match cuda::compile_ptx(src, arch) {
                Ok(ptx) => {
                    let target = format!(".target {}", arch.replace("compute_", "sm_"));
                    let fma = ptx.lines().filter(|l| l.trim_start().starts_with("fma.")).count();
                    let entries: Vec<&str> = ptx
                        .lines()
                        .filter_map(|l| l.split(".entry ").nth(1))
                        .map(|r| r.split(|c: char| c == '(' || c.is_whitespace()).next().unwrap_or(""))
                        .collect();
                    println!("  {name} {arch}: {} bytes of PTX, entries {entries:?}, {fma} fma", ptx.len());
                    if !ptx.contains(&target) {
                        failures.push(format!("{name} {arch}: PTX lacks `{target}`"));
                    }
                    if entries.is_empty() {
                        failures.push(format!("{name} {arch}: no kernel entry in the PTX"));
                    }
                    if fma != 0 {
                        failures.push(format!("{name} {arch}: {fma} fused multiply-adds despite --fmad=false"));
                    }
                }
                Err(e) => failures.push(format!("{name} {arch}: {e}")),
            }
        }
    }
    let law = cuda::compile_ptx(cuda::LAW_EVAL_SOURCE, "compute_90").unwrap_or_default();
    if !law.contains(&format!(".entry {}", cuda::LAW_EVAL_KERNEL)) {
        failures.push(format!("law_eval.cu: no `.entry {}`", cuda::LAW_EVAL_KERNEL));
    }
    assert!(failures.is_empty(), "kernel compilation failed:\n{}", failures.join("\n"));
}

/// The failure path: a kernel with a warning (an unused variable) is rejected, and a
/// broken layout assert is a compile error (so the header's asserts really are checked).
#[test]
fn warnings_and_broken_layout_asserts_are_rejected() {
    if cuda::nvrtc().is_err() {
        return skip::skip(NO_NVRTC);
    }
    let warn = "extern \"C\" __global__ void k(int* p) { int unused_variable; p[0] = 1; }";
    let e = cuda::compile_ptx(warn, "compute_90").expect_err("a warning must fail the compilation");
    assert!(matches!(e, cuda::CudaError::CompileWarnings { .. }), "{e}");
    assert!(e.to_string().to_lowercase().contains("warning"), "{e}");
    let bad = "#include \"law.cuh\"\nstatic_assert(sizeof(ContactParams) == 40, \"wrong on purpose\");\n\
               extern \"C\" __global__ void k() {}";
    let e = cuda::compile_ptx(bad, "compute_80").expect_err("a false static_assert must fail");
    assert!(matches!(&e, cuda::CudaError::Compile { log, .. } if log.contains("wrong on purpose")), "{e}");
}

#[test]
fn cached_compilation_returns_the_same_ptx() {
    if cuda::nvrtc().is_err() {
        return skip::skip(NO_NVRTC);
    }
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("bdem").join("ptx");
    let fresh = cuda::compile_ptx(cuda::LAW_EVAL_SOURCE, "compute_80").unwrap();
    let first = cuda::compile_ptx_cached_in(Some(&dir), cuda::LAW_EVAL_SOURCE, "compute_80").unwrap();
    let files: Vec<_> = std::fs::read_dir(&dir).unwrap().flatten().map(|e| e.file_name()).collect();
    assert_eq!(files.len(), 1, "one cache file, no temporaries: {files:?}");
    assert_eq!(fresh, first);
    // Mark the stored file: a second call must return it from the cache, not recompile.
    let stored = dir.join(&files[0]);
    std::fs::write(&stored, format!("{first}\n// bdem cache hit\n")).unwrap();
    let second = cuda::compile_ptx_cached_in(Some(&dir), cuda::LAW_EVAL_SOURCE, "compute_80").unwrap();
    assert!(second.ends_with("// bdem cache hit\n"), "the second call did not read the cache");
    assert_eq!(second.trim_end_matches("\n// bdem cache hit\n"), first);
}
