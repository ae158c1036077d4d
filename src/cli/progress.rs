//! A DE progress bar on the terminal (stderr), silent when stderr is not one.

use crate::optim::{GenerationReport, Observer};
use indicatif::{ProgressBar, ProgressStyle};
use std::io::IsTerminal;

/// An [`Observer`] that drives an indicatif bar, one tick per generation.
pub struct DeProgress {
    bar: Option<ProgressBar>,
}

impl DeProgress {
    /// A bar for `generations` generations, or nothing off a terminal.
    pub fn new(label: &str, generations: usize) -> Self {
        let bar = std::io::stderr().is_terminal().then(|| {
            let bar = ProgressBar::new(generations as u64);
            bar.set_style(
                ProgressStyle::with_template("{prefix} [{bar:30}] gen {pos}/{len} {msg}")
                    .expect("static template")
                    .progress_chars("=> "),
            );
            bar.set_prefix(label.to_string());
            bar
        });
        DeProgress { bar }
    }

    pub fn finish(&self) {
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
    }
}

impl Observer for DeProgress {
    fn observe(&mut self, g: &GenerationReport<'_>) {
        if let Some(bar) = &self.bar {
            bar.set_position(g.generation as u64);
            if g.best_violation == 0.0 {
                bar.set_message(format!("best r_c {:.6}", -g.best_cost));
            } else {
                bar.set_message(format!(
                    "no feasible gain yet (violation {:.3e})",
                    g.best_violation
                ));
            }
        }
    }
}
