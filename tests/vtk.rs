//! VTK output parses back as XML and holds the right counts: one point per active
//! particle, one vertex cell per particle plus one line cell per bond, bond kinds and
//! break steps equal to the bond list's.

use bdem::bond::BondState;
use bdem::deck::{presets::preset, Deck};
use bdem::output::vtk::VtkSeries;
use bdem::protocol::uniaxial::{prepare, Compression, Quiet, RunOptions};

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
    let mut c = Compression::start(prepare(&deck, &RunOptions::default(), &mut Quiet).unwrap(), &deck).unwrap();
    series.write_frame(dir.path(), &c.system).unwrap();
    c.run(&deck, &mut Quiet, &mut |_| Ok(true)).unwrap();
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

/// `bdem render` draws the frame closest to the requested strain (PNG and SVG), and says
/// how to get frames when a run has none.
#[test]
fn render_draws_the_closest_frame_and_explains_missing_frames() {
    let bin = env!("CARGO_BIN_EXE_bdem");
    let d = tempfile::tempdir().unwrap();
    let run = d.path().join("run");
    let st = std::process::Command::new(bin)
        .args(["run", "--preset", "small", "--quiet", "--set", "loading.eps_max=0.004", "--vtk-every", "2000", "--out"])
        .arg(&run)
        .status()
        .unwrap();
    assert!(st.success());
    let o = std::process::Command::new(bin)
        .args(["render"])
        .arg(&run)
        .args(["--strain", "0.002", "--width", "400"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let out = String::from_utf8_lossy(&o.stdout);
    let eps: f64 = out.split("eps = ").nth(1).unwrap().split_whitespace().next().unwrap().parse().unwrap();
    assert!((eps - 0.002).abs() < 0.001, "frame at eps {eps}");
    let png = std::fs::read(run.join("render_eps_0.0020.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    assert_eq!(u32::from_be_bytes(png[16..20].try_into().unwrap()), 400);
    assert!(std::fs::read_to_string(run.join("render_eps_0.0020.svg")).unwrap().contains("<svg"));
    let empty = d.path().join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    let o = std::process::Command::new(bin).args(["render"]).arg(&empty).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("run with --vtk-every N"));
}
