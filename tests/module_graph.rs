//! The crate's modules form no import cycle (issue 28: "dependencies run downhill"):
//! `scripts/module-cycles.py src` builds the graph of which module names which (comments
//! and unit tests left out) and lists every strongly connected component of more than one
//! module. A new cycle fails here, naming its modules. Needs python3 (CI has it; the test
//! fails, never skips, without it).

use std::process::Command;

#[test]
fn the_crate_has_no_module_cycle() {
    let root = env!("CARGO_MANIFEST_DIR");
    let o = Command::new("python3")
        .args(["scripts/module-cycles.py", "src"])
        .current_dir(root)
        .output()
        .expect("python3 runs scripts/module-cycles.py");
    let out = String::from_utf8_lossy(&o.stdout);
    let last = out.lines().rfind(|l| l.contains("cycle(s)")).unwrap_or("");
    let cycles: Vec<&str> = out.lines().filter(|l| l.starts_with("cycle:")).collect();
    assert!(o.status.success() && last.ends_with(" 0 cycle(s)"), "{last}\n{}", cycles.join("\n"));
    // The graph is the crate's, not an empty one.
    let modules: usize = last.split_whitespace().next().and_then(|n| n.parse().ok()).unwrap_or(0);
    assert!(modules > 50, "{last}");
}
