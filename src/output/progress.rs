//! The progress of a run on the terminal (`bdem run`, `bdem bench`): a bar with its ETA
//! on a terminal, a plain line every 10 % on a pipe or a log file ([`Progress`]).

use crate::protocol::Observer;
use indicatif::{ProgressBar, ProgressStyle};
use std::io::IsTerminal;
use std::time::Instant;

/// The bar on a terminal: at most 54 columns before the message (the longest phase name,
/// "compression (cuda)", included), so that the bar and a typical message ("eps 0.0123
/// sigma_yy 1.234e6 Pa", "3 of 16 samples running") fit one line of an 80-column
/// terminal; a longer message is cut at the terminal's width (`wide_msg`), never wrapped.
fn bar_style() -> ProgressStyle {
    ProgressStyle::with_template("{prefix:>11} [{bar:18}] {percent:>3}% ETA {eta:>4} {wide_msg}")
        .expect("template")
        .progress_chars("=> ")
}

/// A duration for people: "42 s", "3 min 05 s", "2 h 07 min".
fn human_duration(seconds: f64) -> String {
    let s = seconds.max(0.0).round() as u64;
    match s {
        0..=59 => format!("{s} s"),
        60..=3599 => format!("{} min {:02} s", s / 60, s % 60),
        _ => format!("{} h {:02} min", s / 3600, (s % 3600) / 60),
    }
}

/// The line printed every 10 % when stderr is not a terminal (a pipe, a log file): the
/// phase, the share done, the steps, the time elapsed and an estimate of the time left
/// (elapsed x steps left / steps done; the compression's total is itself an estimate, so
/// past it no time left is given), then the run's message.
fn progress_line(name: &str, done: u64, total: u64, elapsed_s: f64, message: &str) -> String {
    let total = total.max(1);
    let left = if done == 0 {
        ", time left not known yet".to_string()
    } else if done < total {
        format!(", about {} left", human_duration(elapsed_s * (total - done) as f64 / done as f64))
    } else {
        ", past the estimated total".to_string()
    };
    format!(
        "[{name}] {}% ({done}/{total} steps, {} elapsed{left}) {message}",
        100 * done.min(total) / total,
        human_duration(elapsed_s)
    )
}

/// The terminal's [`Observer`]: a bar with ETA on a terminal, plain lines every 10 % otherwise (elapsed and
/// estimated time left).
pub struct Progress {
    quiet: bool,
    tty: bool,
    bar: Option<ProgressBar>,
    total: u64,
    next_line: u64,
    name: String,
    t0: Instant,
}

impl Progress {
    /// Progress on stderr; nothing with `quiet`.
    pub fn new(quiet: bool) -> Self {
        Progress {
            quiet,
            tty: std::io::stderr().is_terminal(),
            bar: None,
            total: 0,
            next_line: 0,
            name: String::new(),
            t0: Instant::now(),
        }
    }
}

impl Observer for Progress {
    fn phase_start(&mut self, name: &str, total: u64) {
        self.name = name.to_string();
        self.total = total.max(1);
        self.next_line = self.total / 10;
        self.t0 = Instant::now();
        if self.quiet {
            return;
        }
        if self.tty {
            let b = ProgressBar::new(self.total);
            b.set_style(bar_style());
            b.set_prefix(name.to_string());
            self.bar = Some(b);
        }
    }
    fn progress(&mut self, done: u64, message: &str) {
        if self.quiet {
            return;
        }
        if let Some(b) = &self.bar {
            b.set_position(done.min(self.total));
            b.set_message(message.to_string());
        } else if done >= self.next_line {
            eprintln!("{}", progress_line(&self.name, done, self.total, self.t0.elapsed().as_secs_f64(), message));
            self.next_line = done + self.total / 10;
        }
    }
    fn phase_end(&mut self, name: &str, steps: u64) {
        if let Some(b) = self.bar.take() {
            b.finish_and_clear();
        }
        if !self.quiet {
            eprintln!("[{name}] done: {steps} steps in {:.1} s", self.t0.elapsed().as_secs_f64());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::{Arc, Mutex};

    /// A terminal of 80 columns that keeps what is drawn on it.
    #[derive(Debug, Clone, Default)]
    struct Term80(Arc<Mutex<Vec<String>>>);

    impl indicatif::TermLike for Term80 {
        fn width(&self) -> u16 {
            80
        }
        fn move_cursor_up(&self, _: usize) -> std::io::Result<()> {
            Ok(())
        }
        fn move_cursor_down(&self, _: usize) -> std::io::Result<()> {
            Ok(())
        }
        fn move_cursor_right(&self, _: usize) -> std::io::Result<()> {
            Ok(())
        }
        fn move_cursor_left(&self, _: usize) -> std::io::Result<()> {
            Ok(())
        }
        fn write_line(&self, s: &str) -> std::io::Result<()> {
            self.0.lock().unwrap().push(s.to_string());
            Ok(())
        }
        fn write_str(&self, s: &str) -> std::io::Result<()> {
            self.write_line(s)
        }
        fn clear_line(&self) -> std::io::Result<()> {
            Ok(())
        }
        fn flush(&self) -> std::io::Result<()> {
            Ok(())
        }
    }

    /// On an 80-column terminal the bar and its message are one line of at most 80
    /// columns, for every phase name and the messages the runs give; a longer message is
    /// cut, not wrapped.
    #[test]
    fn bar_and_message_fit_one_line_of_80_columns() {
        // Each phase with the longest message it gives (uniaxial.rs, gpu_batch.rs).
        let phases = [
            ("deposition", ""),
            ("settle", "rms speed -1.234e-3 m/s"),
            ("relax", "rms speed -1.234e-3 m/s"),
            ("compression", "eps 0.0123 sigma_yy -1.234e8 Pa"),
            ("compression (cuda)", "400 of 400 samples running"),
        ];
        let long = "x".repeat(120);
        for (name, longest) in phases {
            for message in [longest, long.as_str()] {
                let term = Term80::default();
                let b = ProgressBar::with_draw_target(
                    Some(1_000_000),
                    indicatif::ProgressDrawTarget::term_like(Box::new(term.clone())),
                );
                b.set_style(bar_style());
                b.set_prefix(name.to_string());
                b.set_message(message.to_string());
                b.set_position(123_456);
                b.tick();
                let drawn = term.0.lock().unwrap().clone();
                // indicatif writes the bar's line, then may write empty strings.
                let last = drawn.iter().rev().find(|l| l.contains(name)).expect("the bar was drawn");
                assert!(!last.contains('\n'), "{last:?}");
                let columns = last.chars().count();
                assert!(columns <= 80, "{name}: {columns} columns: {last:?}");
                if message.len() < 40 {
                    assert!(last.ends_with(message), "{name}: the message is cut: {last:?}");
                }
            }
        }
    }

    /// Piped, a line gives the time elapsed and an estimate of the time left.
    #[test]
    fn piped_progress_lines_give_the_time_left() {
        assert_eq!(
            progress_line("compression", 250, 1000, 30.0, "eps 0.0010 sigma_yy 1.000e5 Pa"),
            "[compression] 25% (250/1000 steps, 30 s elapsed, about 1 min 30 s left) eps 0.0010 sigma_yy 1.000e5 Pa"
        );
        assert_eq!(
            progress_line("settle", 100, 1000, 4000.0, ""),
            "[settle] 10% (100/1000 steps, 1 h 06 min elapsed, about 10 h 00 min left) "
        );
        assert!(progress_line("compression", 1200, 1000, 60.0, "")
            .contains("100% (1200/1000 steps, 1 min 00 s elapsed, past the estimated total)"));
        assert!(progress_line("deposition", 0, 0, 0.0, "").contains("0 s elapsed, time left not known yet"));
    }
}
