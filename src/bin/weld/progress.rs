//! The progress bar on stderr, drawn from the library's per-iteration progress reports:
//! done/total and the time left for an iteration budget, elapsed/limit for a time budget.

use std::io::IsTerminal;
use std::time::Duration;

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use weld::render::{Budget, Progress};

/// A progress bar shown only when stderr is a terminal; cleared when dropped.
pub struct Bar {
    bar: Option<ProgressBar>,
}

impl Bar {
    /// A bar for a render to `budget`.
    pub fn new(budget: Budget) -> Bar {
        let bar = std::io::stderr().is_terminal().then(|| {
            let len = match budget {
                Budget::Iterations(n) => n,
                Budget::Time(_) => 1000,
            };
            let bar = ProgressBar::with_draw_target(Some(len), ProgressDrawTarget::stderr());
            let style = ProgressStyle::with_template("{bar:40} {msg}")
                .unwrap_or_else(|_| ProgressStyle::default_bar());
            bar.set_style(style);
            bar.enable_steady_tick(Duration::from_millis(250));
            bar
        });
        Bar { bar }
    }

    /// Shows `p`.
    pub fn update(&mut self, p: &Progress) {
        let Some(bar) = &self.bar else { return };
        match p.budget {
            Budget::Iterations(_) => bar.set_position(p.iterations),
            Budget::Time(t) => bar.set_position(((p.seconds / t) * 1000.0).min(1000.0) as u64),
        }
        bar.set_message(message(p));
    }
}

/// The text beside the bar: `12/40 it, 3.1 s, 9.2 s left, 3.88 it/s` for an iteration
/// budget (the time left from the mean time per iteration so far), `3.1 s / 10 s, 12 it,
/// 3.88 it/s` for a time budget.
pub fn message(p: &Progress) -> String {
    let rate = p.iterations as f64 / p.seconds.max(1e-9);
    let dropped = match p.dropped {
        0 => String::new(),
        n => format!(", {n} dropped"),
    };
    match p.budget {
        Budget::Iterations(n) => {
            let left = n.saturating_sub(p.iterations) as f64 / rate.max(1e-9);
            format!(
                "{}/{n} it, {:.1} s, {:.1} s left, {rate:.2} it/s{dropped}",
                p.iterations, p.seconds, left
            )
        }
        Budget::Time(t) => format!(
            "{:.1} s / {t} s, {} it, {rate:.2} it/s{dropped}",
            p.seconds, p.iterations
        ),
    }
}

impl Drop for Bar {
    fn drop(&mut self) {
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_show_done_total_and_time_left_or_elapsed_and_limit() {
        let p = Progress {
            iterations: 10,
            seconds: 2.0,
            budget: Budget::Iterations(40),
            dropped: 0,
        };
        assert_eq!(message(&p), "10/40 it, 2.0 s, 6.0 s left, 5.00 it/s");
        let t = Progress {
            budget: Budget::Time(30.0),
            dropped: 3,
            ..p
        };
        assert_eq!(message(&t), "2.0 s / 30 s, 10 it, 5.00 it/s, 3 dropped");
    }
}
