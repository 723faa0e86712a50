//! Progress display of a batch.

use super::Row;
use ascent::optimizer::sqp;
use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// Progress display: bars on a terminal, log lines otherwise, nothing when quiet.
pub(super) struct Progress {
    bars: Option<(MultiProgress, ProgressBar)>,
    plain: bool,
    total: usize,
    done: Mutex<(usize, usize)>,
}

impl Progress {
    pub(super) fn new(total: usize, quiet: bool) -> Progress {
        let terminal = !quiet && std::io::stderr().is_terminal();
        let bars = terminal.then(|| {
            let mp = MultiProgress::with_draw_target(ProgressDrawTarget::stderr());
            let bar = mp.add(ProgressBar::new(total as u64));
            bar.set_style(
                ProgressStyle::with_template("{elapsed_precise} [{bar:30}] {pos}/{len} {msg}")
                    .unwrap()
                    .progress_chars("=> "),
            );
            bar.set_message("failures: 0");
            bar.enable_steady_tick(Duration::from_millis(200));
            (mp, bar)
        });
        Progress {
            bars,
            plain: !quiet && !terminal,
            total,
            done: Mutex::new((0, 0)),
        }
    }

    /// A live line for one running problem.
    pub(super) fn start(&self, name: &str, mode: &str) -> Option<ProgressBar> {
        let (mp, main) = self.bars.as_ref()?;
        let line = mp.insert_before(main, ProgressBar::new_spinner());
        line.set_style(ProgressStyle::with_template("  {spinner} {prefix}: {msg}").unwrap());
        line.set_prefix(name.to_string());
        line.set_message(format!("{mode}..."));
        line.enable_steady_tick(Duration::from_millis(120));
        Some(line)
    }

    pub(super) fn finish(&self, line: Option<ProgressBar>, row: &Row, reused: bool) {
        let (done, failed) = {
            let mut d = self.done.lock().unwrap();
            d.0 += 1;
            if !row.ok {
                d.1 += 1;
            }
            *d
        };
        if let Some(line) = line {
            line.finish_and_clear();
        }
        if let Some((_, main)) = &self.bars {
            main.inc(1);
            main.set_message(format!("failures: {failed}"));
        } else if self.plain {
            eprintln!(
                "[{done}/{}] {}: {} ({}{}, {:.2} s)",
                self.total,
                row.folder,
                row.status,
                row.mode,
                if reused { ", reused" } else { "" },
                row.wall_time_s
            );
        }
    }

    pub(super) fn end(&self) {
        if let Some((_, main)) = &self.bars {
            main.finish_and_clear();
        }
    }
}

/// Live-line callback for an optimization.
pub(super) fn optimizer_progress(line: &Option<ProgressBar>) -> Option<sqp::ProgressFn> {
    let line = line.clone()?;
    Some(Arc::new(move |r: &sqp::IterRecord| {
        line.set_message(format!(
            "iteration {} objective {:.9e} violation {:.2e}",
            r.iteration, r.objective, r.max_violation
        ))
    }))
}
