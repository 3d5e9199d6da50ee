//! The run tables through `csv` keep the bytes of the hand-written format they replace
//! (`writeln!` with `{:e}` for reals, kept below as the reference), and read back.

use super::*;
use std::fmt::Write;

/// `stress_strain.csv` as bdem wrote it before the `csv` crate (commit fb742aa).
fn old_stress_strain_csv(records: &[Record]) -> String {
    let mut s = String::from(
        "eps_yy,sigma_yy_contacts_pa,sigma_yy_wall_pa,sigma_xx_contacts_pa,sigma_xy_contacts_pa,\
bonds_intact,broken_tension,broken_shear,kinetic_energy_j,step,time_s,sigma_yy_bottom_wall_pa\n",
    );
    for r in records {
        let _ = writeln!(
            s,
            "{:e},{:e},{:e},{:e},{:e},{},{},{},{:e},{},{:e},{:e}",
            r.eps_yy,
            r.sigma_yy_contacts_pa,
            r.sigma_yy_wall_pa,
            r.sigma_xx_contacts_pa,
            r.sigma_xy_contacts_pa,
            r.bonds_intact,
            r.broken_tension,
            r.broken_shear,
            r.kinetic_energy_j,
            r.step,
            r.time_s,
            r.sigma_yy_bottom_wall_pa
        );
    }
    s
}

/// `breaks.csv` as bdem wrote it before the `csv` crate.
fn old_breaks_csv(breaks: &[BreakRecord]) -> String {
    let mut s = String::from("step,time_s,eps_yy,i,j,mode,x_m,y_m\n");
    for b in breaks {
        let mode = match b.mode {
            BreakMode::Tension => "tension",
            BreakMode::Shear => "shear",
        };
        let _ =
            writeln!(s, "{},{:e},{:e},{},{},{},{:e},{:e}", b.step, b.time_s, b.eps_yy, b.i, b.j, mode, b.x_m, b.y_m);
    }
    s
}

/// Reals of every kind the `{:e}` form has: zeros of both signs, negative, tiny (the
/// smallest subnormal), huge, round and unround, and the non-finite ones.
const REALS: [f64; 14] = [
    0.0,
    -0.0,
    1e-3,
    -2.5e9,
    1.0,
    0.1 + 0.2,
    6.486909896090743e-10,
    f64::MIN_POSITIVE,
    5e-324,
    f64::MAX,
    -1.7976931348623157e308,
    f64::NAN,
    f64::INFINITY,
    f64::NEG_INFINITY,
];

fn record(k: usize) -> Record {
    let x = |o: usize| REALS[(k + o) % REALS.len()];
    let n = [0, 1, 7999, usize::MAX][k % 4];
    Record {
        eps_yy: x(0),
        sigma_yy_contacts_pa: x(1),
        sigma_yy_wall_pa: x(2),
        sigma_yy_bottom_wall_pa: x(3),
        sigma_xx_contacts_pa: x(4),
        sigma_xy_contacts_pa: x(5),
        bonds_intact: n,
        broken_tension: n / 3,
        broken_shear: k,
        kinetic_energy_j: x(6),
        step: [0, 1, 1_606_064, u64::MAX][(k + 1) % 4],
        time_s: x(7),
    }
}

fn break_record(k: usize) -> BreakRecord {
    let x = |o: usize| REALS[(k + o) % REALS.len()];
    BreakRecord {
        step: [0, 1, 1_606_064, u64::MAX][k % 4],
        time_s: x(0),
        i: [0, 3, u32::MAX][k % 3],
        j: k as u32,
        mode: if k % 2 == 0 { BreakMode::Tension } else { BreakMode::Shear },
        x_m: x(1),
        y_m: x(2),
        eps_yy: x(3),
    }
}

#[test]
fn run_tables_keep_the_hand_written_bytes() {
    for n in [0, 1, 2 * REALS.len()] {
        let records: Vec<Record> = (0..n).map(record).collect();
        assert_eq!(stress_strain_csv(&records), old_stress_strain_csv(&records), "{n} records");
        let breaks: Vec<BreakRecord> = (0..n).map(break_record).collect();
        assert_eq!(breaks_csv(&breaks), old_breaks_csv(&breaks), "{n} breaks");
    }
    assert_eq!(stress_strain_csv(&[]).lines().count(), 1, "the header above no row");
}

/// What is written reads back to the same values (bit for bit: the text written again
/// is the same), by header name.
#[test]
fn run_tables_read_back() {
    let records: Vec<Record> = (0..2 * REALS.len()).map(record).collect();
    let text = stress_strain_csv(&records);
    let rows: Vec<StressStrainRow> = read_table(&text).unwrap();
    assert_eq!(rows.len(), records.len());
    assert_eq!(write_table(columns::<StressStrainRow>(), &rows), text);
    assert_eq!(rows[3].step, records[3].step);
    assert_eq!(rows[3].eps_yy.to_bits(), records[3].eps_yy.to_bits());
    let breaks: Vec<BreakRecord> = (0..7).map(break_record).collect();
    let text = breaks_csv(&breaks);
    let rows: Vec<BreakRow> = read_table(&text).unwrap();
    assert_eq!(rows[1].mode, BreakMode::Shear);
    assert_eq!(write_table(columns::<BreakRow>(), &rows), text);
}

/// A `stress_strain.csv` of a run recorded before the bottom wall's column reads with
/// None there; a column the record does not know is ignored, one it needs is an error
/// that names it.
#[test]
fn older_and_wider_files_read() {
    let old = "eps_yy,sigma_yy_contacts_pa,sigma_yy_wall_pa,sigma_xx_contacts_pa,sigma_xy_contacts_pa,\
bonds_intact,broken_tension,broken_shear,kinetic_energy_j,step,time_s\n\
1e-4,2.5e6,2.4e6,-1e3,0e0,587,0,1,1.5e-9,1000,6.5e-7\n";
    let rows: Vec<StressStrainRow> = read_table(old).unwrap();
    assert_eq!(rows.len(), 1);
    assert_eq!((rows[0].eps_yy, rows[0].bonds_intact, rows[0].sigma_yy_bottom_wall_pa), (1e-4, 587, None));
    let wider = old.replacen("time_s", "time_s,extra", 1).replacen("6.5e-7", "6.5e-7,x", 1);
    assert_eq!(read_table::<StressStrainRow>(&wider).unwrap(), rows);
    let e = read_table::<StressStrainRow>(&old.replacen("kinetic_energy_j", "ke", 1)).unwrap_err().to_string();
    assert!(e.contains("kinetic_energy_j"), "{e}");
}

/// The header is the record's field names, in order; a type that is no struct has none.
#[test]
fn columns_are_the_field_names() {
    assert_eq!(columns::<BreakRow>().join(","), "step,time_s,eps_yy,i,j,mode,x_m,y_m");
    assert!(columns::<f64>().is_empty());
}
