//! The progress bar on stderr, drawn from the library's per-iteration progress reports.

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
        let dropped = match p.dropped {
            0 => String::new(),
            n => format!(", {n} dropped"),
        };
        bar.set_message(format!(
            "{} it, {:.1} s, {:.2} it/s{dropped}",
            p.iterations,
            p.seconds,
            p.iterations as f64 / p.seconds.max(1e-9)
        ));
    }
}

impl Drop for Bar {
    fn drop(&mut self) {
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
    }
}
