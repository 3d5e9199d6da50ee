//! VTK output parses back as XML and holds the right counts: one point per active
//! particle, one vertex cell per particle plus one line cell per bond, bond kinds and
//! break steps equal to the bond list's.

use bdem::deck::{presets::preset, Deck};
use bdem::output::vtk::VtkSeries;
use bdem::physics::bond::BondState;
use bdem::protocol::{prepare, LoadingPhase, Quiet, RunOptions};

fn array<'a>(doc: &'a roxmltree::Document, name: &str) -> Vec<&'a str> {
    let node = doc
        .descendants()
        .find(|n| n.has_tag_name("DataArray") && n.attribute("Name") == Some(name))
        .unwrap_or_else(|| panic!("no DataArray {name}"));
    node.text().unwrap_or("").split_whitespace().collect()
}

#[test]
fn frames_parse_back_with_the_right_counts() {
    // A short bond length so that bonds break early in both modes.
    let deck = Deck::from_toml_with_overrides(
        preset("small").unwrap(),
        &[
            "contact.d_crit_over_r_max=0.01".into(),
            "loading.eps_max=0.012".into(),
            "loading.confinement=unconfined".into(),
        ],
    )
    .unwrap();
    let dir = tempfile::tempdir().unwrap();
    let mut series = VtkSeries::new();
    let mut c = LoadingPhase::start(prepare(&deck, &RunOptions::default(), &mut Quiet).unwrap(), &deck).unwrap();
    series.write_frame(dir.path(), &c.system).unwrap();
    c.run(&mut Quiet, &mut |_| Ok(true)).unwrap();
    series.write_frame(dir.path(), &c.system).unwrap();
    let s = &c.system;
    assert!(s.bonds.broken_tension + s.bonds.broken_shear > 0, "the case must break bonds");

    let text = std::fs::read_to_string(dir.path().join(format!("frame_{:010}.vtu", s.step))).unwrap();
    let doc = roxmltree::Document::parse(&text).expect("well-formed XML");
    let piece = doc.descendants().find(|n| n.has_tag_name("Piece")).unwrap();
    let active = (0..s.particles.len()).filter(|&i| s.particles.active[i]).count();
    let nb = s.bonds.len();
    assert_eq!(piece.attribute("NumberOfPoints").unwrap().parse::<usize>().unwrap(), active);
    assert_eq!(piece.attribute("NumberOfCells").unwrap().parse::<usize>().unwrap(), active + nb);
    let points = doc.descendants().find(|n| n.has_tag_name("Points")).unwrap();
    let coords = points.descendants().find(|n| n.has_tag_name("DataArray")).unwrap().text().unwrap();
    assert_eq!(coords.split_whitespace().count(), 3 * active);
    assert_eq!(array(&doc, "radius").len(), active);
    assert_eq!(array(&doc, "velocity").len(), 3 * active);
    assert_eq!(array(&doc, "force").len(), 3 * active);
    assert_eq!(array(&doc, "connectivity").len(), active + 2 * nb);
    assert_eq!(array(&doc, "offsets").len(), active + nb);
    let types = array(&doc, "types");
    assert_eq!(types.iter().filter(|t| **t == "3").count(), nb);
    let kind = array(&doc, "kind");
    let count = |k: &str| kind.iter().filter(|x| **x == k).count();
    assert_eq!(count("0"), active);
    assert_eq!(count("1"), s.bonds.intact());
    assert_eq!(count("2"), s.bonds.broken_tension);
    assert_eq!(count("3"), s.bonds.broken_shear);
    let steps = array(&doc, "break_step");
    let broken: Vec<i64> =
        s.bonds.bonds.iter().map(|b| if b.state == BondState::Intact { -1 } else { b.broken_step as i64 }).collect();
    let written: Vec<i64> = steps[active..].iter().map(|x| x.parse().unwrap()).collect();
    assert_eq!(written, broken);
    let intact_sum: u64 = array(&doc, "intact_bonds").iter().map(|x| x.parse::<u64>().unwrap()).sum();
    assert_eq!(intact_sum, 2 * s.bonds.intact() as u64);

    let pvd = std::fs::read_to_string(dir.path().join("series.pvd")).unwrap();
    let doc = roxmltree::Document::parse(&pvd).expect("well-formed collection");
    assert_eq!(doc.descendants().filter(|n| n.has_tag_name("DataSet")).count(), 2);
    assert_eq!(VtkSeries::existing(dir.path()).len(), 2);
}

/// A short run of the `small` preset with VTK frames (eps_max 0.004, a frame every 2000
/// steps) in `dir/run`.
fn run_with_frames(dir: &std::path::Path) -> std::path::PathBuf {
    let run = dir.join("run");
    let st = std::process::Command::new(env!("CARGO_BIN_EXE_bdem"))
        .args(["run", "--preset", "small", "--quiet", "--set", "loading.eps_max=0.004", "--vtk-every", "2000", "--out"])
        .arg(&run)
        .status()
        .unwrap();
    assert!(st.success());
    run
}

fn render(run: &std::path::Path, args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_bdem")).arg("render").arg(run).args(args).output().unwrap()
}

/// The strain of the frame `bdem render` says it drew ("frame at eps = X -> ...").
fn drawn_strain(o: &std::process::Output) -> String {
    let out = String::from_utf8_lossy(&o.stdout);
    out.split("frame at eps = ")
        .nth(1)
        .unwrap_or_else(|| panic!("{out}"))
        .split_whitespace()
        .next()
        .unwrap()
        .to_string()
}

/// `bdem render` draws the frame closest to the requested strain (PNG and SVG), names
/// the files after the strain of that frame (not the request), and says how to get frames
/// when a run has none.
#[test]
fn render_draws_the_closest_frame_named_after_its_strain_and_explains_missing_frames() {
    let d = tempfile::tempdir().unwrap();
    let run = run_with_frames(d.path());
    // 0.0021 is not a frame's strain: the files carry the strain of the frame drawn.
    let o = render(&run, &["--strain", "0.0021", "--width", "400"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(o.stderr.is_empty(), "no note inside the frames: {}", String::from_utf8_lossy(&o.stderr));
    let eps = drawn_strain(&o);
    assert!(approx::abs_diff_eq!(eps.parse::<f64>().unwrap(), 0.0021, epsilon = 0.001), "frame at eps {eps}");
    assert_ne!(eps, "0.0021", "the frames of this run are not at 0.0021 (pick another request)");
    let png = std::fs::read(run.join(format!("render_eps_{eps}.png"))).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    assert_eq!(u32::from_be_bytes(png[16..20].try_into().unwrap()), 400);
    assert!(std::fs::read_to_string(run.join(format!("render_eps_{eps}.svg"))).unwrap().contains("<svg"));
    assert!(!run.join("render_eps_0.0021.png").exists(), "named after the request, not the frame");
    let empty = d.path().join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    let o = render(&empty, &[]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("run with --vtk-every N"));
}

/// A strain beyond the run's last frame draws the last frame and says so (which frame,
/// at which strain); one before the first draws the first. Negative strains are taken
/// after `--strain` without `=`, exponents included.
#[test]
fn render_outside_the_frames_draws_the_nearest_end_and_says_so() {
    let d = tempfile::tempdir().unwrap();
    let run = run_with_frames(d.path());
    let last = render(&run, &["--strain", "0.004", "--width", "200"]);
    assert!(last.status.success(), "{}", String::from_utf8_lossy(&last.stderr));
    let o = render(&run, &["--strain", "0.5", "--width", "200"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let e = String::from_utf8_lossy(&o.stderr);
    let end = drawn_strain(&o);
    let near_end: f64 = drawn_strain(&last).parse().unwrap();
    assert!(end.parse::<f64>().unwrap() >= near_end, "the last frame: {end} < {near_end}");
    assert!(near_end > 0.0035, "the run ends near eps 0.004: {near_end}");
    assert!(
        e.contains(&format!("--strain 0.5 is beyond the run's last frame (eps = {end}): drawing that last frame")),
        "{e}"
    );
    for neg in ["-0.5", "-1e-1"] {
        let o = render(&run, &["--strain", neg, "--width", "200"]);
        let e = String::from_utf8_lossy(&o.stderr);
        assert!(o.status.success(), "--strain {neg}: {e}");
        assert_eq!(drawn_strain(&o), "0.0000", "the first frame");
        assert!(e.contains("is before the run's first frame (eps = 0.0000): drawing that first frame"), "{e}");
        assert!(run.join("render_eps_0.0000.png").exists());
    }
    // A small negative strain is the first frame, no note; not a `-0.0000` file.
    let o = render(&run, &["--strain", "-1e-9", "--width", "200"]);
    assert!(o.status.success() && o.stderr.is_empty(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(!run.join("render_eps_-0.0000.png").exists());
    let o = render(&run, &["--strain", "nan"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--strain NaN is out of range: allowed a finite number"));
}

/// A run folder that does not exist: "not found", exit code 2, no file written.
#[test]
fn render_of_a_missing_folder_says_not_found() {
    let d = tempfile::tempdir().unwrap();
    let missing = d.path().join("no-such-run");
    let o = render(&missing, &["--strain", "0.01"]);
    assert_eq!(o.status.code(), Some(2));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains(&format!("run folder {} not found", missing.display())), "{e}");
    assert!(!missing.exists());
}
