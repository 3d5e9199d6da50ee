//! The validation tables through `csv` keep the bytes of the hand-written format they
//! replace (kept below as the reference), quoting included.

use super::super::compare::Criterion;
use super::super::trajectory::Frame;
use super::*;
use crate::physics::math::Vec2;
use std::fmt::Write;

/// The frame table as bdem wrote it before the `csv` crate (commit fb742aa).
fn old_frames_csv(t: &Trajectory) -> String {
    let mut s = String::from("step,particle,x_m,y_m,vx_m_per_s,vy_m_per_s,fx_n,fy_n\n");
    for f in &t.frames {
        for p in 0..f.pos.len() {
            let _ = writeln!(
                s,
                "{},{p},{:e},{:e},{:e},{:e},{:e},{:e}",
                f.step, f.pos[p].x, f.pos[p].y, f.vel[p].x, f.vel[p].y, f.force[p].x, f.force[p].y
            );
        }
    }
    s
}

fn old_csv_field(s: &str) -> String {
    if s.contains([',', '"']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// The checks table as bdem wrote it before the `csv` crate.
fn old_results_csv(checks: &[Check]) -> String {
    let mut s = String::from("case,quantity,bdem,peer,error,criterion,limit,pass\n");
    for c in checks {
        let (kind, limit) = match c.criterion {
            Criterion::Relative { tolerance } => ("relative", tolerance),
            Criterion::AtMost { bound } => ("at_most", bound),
            Criterion::AtLeast { threshold } => ("at_least", threshold),
            Criterion::Info => ("info", f64::NAN),
        };
        let _ = writeln!(
            s,
            "{},{},{:e},{:e},{:e},{kind},{limit:e},{}",
            old_csv_field(&c.case),
            old_csv_field(&c.quantity),
            c.bdem,
            c.peer,
            c.error,
            c.pass
        );
    }
    s
}

const REALS: [f64; 10] = [0.0, -0.0, 1e-3, -2.5e9, 1.0, 5e-324, f64::MAX, f64::NAN, f64::INFINITY, 0.1 + 0.2];

fn v(k: usize) -> Vec2 {
    Vec2 { x: REALS[k % REALS.len()], y: REALS[(k + 3) % REALS.len()] }
}

#[test]
fn frame_tables_keep_the_hand_written_bytes() {
    let frame = |step: u64, n: usize| Frame {
        step,
        pos: (0..n).map(v).collect(),
        vel: (0..n).map(|k| v(k + 1)).collect(),
        force: (0..n).map(|k| v(k + 2)).collect(),
        series: vec![],
    };
    let mut t = Trajectory::default();
    assert_eq!(frames_csv(&t), old_frames_csv(&t), "no frame");
    t.frames = vec![frame(0, 12), frame(7, 0), frame(u64::MAX, 3)];
    assert_eq!(frames_csv(&t), old_frames_csv(&t));
}

#[test]
fn check_tables_keep_the_hand_written_bytes() {
    let criteria = [
        Criterion::Relative { tolerance: 1e-6 },
        Criterion::AtMost { bound: 2.5 },
        Criterion::AtLeast { threshold: -0.0 },
        Criterion::Info,
    ];
    let quantities = ["normal force", "F_n of particle 1, worst step 40", "a \"quoted\" name", "x,y"];
    let checks: Vec<Check> = (0..12)
        .map(|k| Check {
            case: ["head_on", "sample, confined"][k % 2].into(),
            quantity: quantities[k % 4].into(),
            bdem: REALS[k % REALS.len()],
            peer: REALS[(k + 1) % REALS.len()],
            error: REALS[(k + 5) % REALS.len()],
            criterion: criteria[(k / 2) % 4],
            pass: k % 3 == 0,
        })
        .collect();
    assert_eq!(results_csv(&[]), old_results_csv(&[]));
    assert_eq!(results_csv(&checks), old_results_csv(&checks));
    let back: Vec<CheckRow> = crate::output::csv::read_table(&results_csv(&checks)).unwrap();
    assert_eq!((back[2].quantity.as_str(), back[3].case.as_str()), ("a \"quoted\" name", "sample, confined"));
}
