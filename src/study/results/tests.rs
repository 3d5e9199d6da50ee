//! `results.csv` through `csv` keeps the bytes of the hand-written format it replaces
//! (kept below as the reference), reads back, and reads every table committed under docs/.

use super::*;
use crate::physics::measure::{EForms, Slope};
use std::collections::BTreeMap;
use std::fmt::Write;

/// The fixed columns of the hand-written `results.csv` (commit fb742aa).
const OLD_FIXED_COLUMNS: &str = "realization,seed,n_particles,youngs_modulus_pa,sigma_c_pa,eps_at_peak,\
peak_at_end_of_curve,e_fit_points,n_bonds_formed,broken_tension,broken_shear,broken_before_loading_tension,\
broken_before_loading_shear,final_eps_yy,stop,dt_s,wall_speed_m_per_s,steps_total,wall_s,backend,deck_hash,\
youngs_modulus_set_pa,youngs_modulus_initial_pa,e_notes,wall_imbalance_at_peak";

/// `results.csv` as bdem wrote it before the `csv` crate.
fn old_results_csv(spec: &StudySpec, rows: &[RunRow]) -> String {
    let mut s = String::from("run_id,index");
    for a in &spec.axes {
        s.push(',');
        s.push_str(&a.name);
    }
    s.push(',');
    s.push_str(OLD_FIXED_COLUMNS);
    s.push('\n');
    let slope = |r: &RunRow, form: &str| {
        super::super::eforms::slope(r, form).and_then(|s| s.slope_pa).map(|e| format!("{e:e}")).unwrap_or_default()
    };
    for r in rows {
        let _ = write!(s, "{},{}", r.id, r.index);
        for a in &spec.axes {
            let _ = write!(s, ",{}", r.value(&a.name));
        }
        let e = r.youngs_modulus_pa.map(|e| format!("{e:e}")).unwrap_or_default();
        let _ = writeln!(
            s,
            ",{},{},{},{e},{:e},{:e},{},{},{},{},{},{},{},{:e},{},{:e},{:e},{},{:.3},{},{},{},{},{},{}",
            r.realization,
            r.seed,
            r.n_particles,
            r.sigma_c_pa,
            r.eps_at_peak,
            r.peak_at_end_of_curve,
            r.e_fit_points,
            r.n_bonds_formed,
            r.broken_tension,
            r.broken_shear,
            r.broken_before_loading_tension,
            r.broken_before_loading_shear,
            r.final_eps_yy,
            r.stop,
            r.dt_s,
            r.wall_speed_m_per_s,
            r.steps_total,
            r.wall_s,
            r.backend,
            r.deck_hash,
            slope(r, "set"),
            slope(r, "initial"),
            super::e_notes(r),
            r.wall_imbalance.map(|x| format!("{x:e}")).unwrap_or_default()
        );
    }
    s
}

fn slope(slope_pa: Option<f64>, note: Option<&'static str>) -> Slope {
    Slope { slope_pa, fit_points: 3, note }
}

/// A run's row; `k` picks the values: unset optional columns, every note, zeros,
/// negatives, tiny and huge reals, a missing axis (NaN), big integers.
fn run_row(k: usize) -> RunRow {
    let mut values = BTreeMap::new();
    values.insert("d_crit".to_string(), [0.05, 0.07, 1e-7, 0.0][k % 4]);
    values.insert("k_t".to_string(), [1.0, 0.1, 10.0, 1e21][k % 4]);
    if k % 5 != 4 {
        values.insert("mu".to_string(), [0.1, 0.0, -0.0, 0.3][k % 4]);
    }
    let e_forms = match k % 3 {
        0 => None,
        1 => Some(EForms {
            band: slope(Some(2.5e9), None),
            set: slope(Some(-5.000445657341996e8), Some("negative slope")),
            initial: slope(None, Some("fewer than 2 points")),
            initial_window_eps: None,
        }),
        _ => Some(EForms {
            band: slope(Some(0.0), Some("zero slope")),
            set: slope(Some(6.73127493990345e9), None),
            initial: slope(Some(1e-300), None),
            initial_window_eps: Some((0.0, 1e-3)),
        }),
    };
    RunRow {
        id: format!("d_crit=0.05__k_t=1__mu=0.1__r{k}"),
        index: k,
        realization: k as u32 + 1,
        seed: [1, u64::MAX][k % 2],
        values,
        n_particles: 4000,
        youngs_modulus_pa: [None, Some(8.065221557231006e9), Some(-1.3773563942743717e7)][k % 3],
        sigma_c_pa: [2.5e9, 0.0, 1.7976931348623157e308][k % 3],
        eps_at_peak: [0.1, 3.0495795706210117e-2, 5e-324][k % 3],
        peak_at_end_of_curve: k % 2 == 0,
        e_fit_points: k,
        n_bonds_formed: 8000,
        broken_tension: 3,
        broken_shear: usize::MAX,
        broken_before_loading_tension: 0,
        broken_before_loading_shear: 1,
        final_eps_yy: 1.0008620154938871e-1,
        stop: ["eps_max", "softened", "validity_limit", ""][k % 4].into(),
        dt_s: 6.486909896090743e-10,
        wall_speed_m_per_s: 0.2,
        steps_total: 1_606_064,
        wall_s: [1.23456, 0.0, 303.1575, 1e6][k % 4],
        backend: ["cpu", "cuda"][k % 2].into(),
        deck_hash: "b3dd33647f6363e32ec97e9c386b06991aa379536ed9b3650bf6b9449e60d837".into(),
        bdem_version: "0".into(),
        git_commit: None,
        e_forms,
        wall_imbalance: [None, Some(1.4129871517661827e-1), Some(0.0)][k % 3],
        bottom_wall_recorded: false,
    }
}

#[test]
fn results_csv_keeps_the_hand_written_bytes() {
    let spec = StudySpec::load("paper").unwrap();
    for n in [0, 1, 12] {
        let rows: Vec<RunRow> = (0..n).map(run_row).collect();
        assert_eq!(results_csv(&spec, &rows), old_results_csv(&spec, &rows), "{n} rows");
    }
}

#[test]
fn one_row_per_run_with_the_axis_columns() {
    let spec = StudySpec::load("paper").unwrap();
    let d = tempfile::tempdir().unwrap();
    let p = d.path().join("results.csv");
    let text = results_csv(&spec, &(0..12).map(run_row).collect::<Vec<_>>());
    std::fs::write(&p, &text).unwrap();
    let t = ResultsTable::read(&p).unwrap();
    assert_eq!(t.axes, ["d_crit", "k_t", "mu"]);
    assert_eq!(t.rows.len(), 12);
    let r = &t.rows[0];
    assert_eq!((r.axis("d_crit"), r.axis("k_t"), r.axis("mu"), r.axis("x")), (Some(0.05), Some(1.0), Some(0.1), None));
    assert_eq!((r.youngs_modulus_pa, r.sigma_c_pa, r.broken_shear), (None, 2.5e9, usize::MAX));
    assert_eq!((r.wall_s, r.backend.as_str(), r.stop.as_str()), (1.235, "cpu", "eps_max"));
    assert!(t.rows[4].axis("mu").unwrap().is_nan(), "a missing axis value is NaN");
    let r = &t.rows[1];
    assert_eq!((r.youngs_modulus_set_pa, r.youngs_modulus_initial_pa), (Some(-5.000445657341996e8), None));
    assert_eq!(r.e_notes, "set: negative slope; initial: fewer than 2 points");
    assert_eq!(t.to_csv(), text, "what is read writes the same bytes");
}

/// Every `results.csv` committed under docs/ reads, and writes back the same bytes; those
/// of studies stored before the last four columns existed read with them empty.
#[test]
fn committed_tables_read_back_to_their_bytes() {
    fn find(dir: &Path, out: &mut Vec<std::path::PathBuf>) {
        for e in std::fs::read_dir(dir).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                find(&p, out);
            } else if p.file_name().is_some_and(|n| n == "results.csv") {
                out.push(p);
            }
        }
    }
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("docs");
    let mut tables = Vec::new();
    find(&root, &mut tables);
    tables.sort();
    assert!(tables.len() >= 6, "the committed study tables: {tables:?}");
    let later = ",youngs_modulus_set_pa,youngs_modulus_initial_pa,e_notes,wall_imbalance_at_peak";
    for p in &tables {
        let dir = p.parent().unwrap().strip_prefix(&root).unwrap().display().to_string();
        let text = std::fs::read_to_string(p).unwrap();
        let t = ResultsTable::read(p).unwrap();
        assert_eq!(t.axes, ["d_crit", "k_t", "mu"], "{dir}");
        assert_eq!(t.rows.len(), text.lines().count() - 1, "{dir}");
        let want = if text.lines().next().unwrap().ends_with(later) {
            text
        } else {
            assert!(t.rows.iter().all(|r| r.e_notes.is_empty() && r.wall_imbalance_at_peak.is_none()), "{dir}");
            let mut lines = text.lines();
            let head = format!("{}{later}\n", lines.next().unwrap());
            head + &lines.map(|l| format!("{l},,,,\n")).collect::<String>()
        };
        assert!(t.to_csv() == want, "{dir}: the table read does not write back to its bytes");
    }
}
