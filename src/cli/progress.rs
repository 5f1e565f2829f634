//! The one progress renderer: a [`ProgressSink`] on stderr — a bar with ETA per task on a
//! terminal, a log line every few seconds (and at the end) otherwise; notes as lines.

use std::io::IsTerminal;
use std::sync::Mutex;
use std::time::Instant;

use indicatif::{ProgressBar, ProgressStyle};
use matmap_data::progress::{Progress, ProgressSink};

/// Seconds between two log lines of one task when stderr is not a terminal.
const LINE_EVERY_S: f64 = 5.0;

struct Task {
    name: String,
    bar: Option<ProgressBar>,
    started: Instant,
    last_line: Instant,
}

pub struct Terminal {
    terminal: bool,
    current: Mutex<Option<Task>>,
}

impl Terminal {
    pub fn new() -> Self {
        Terminal { terminal: std::io::stderr().is_terminal(), current: Mutex::new(None) }
    }

    /// As the handle that library option structs take.
    pub fn shared() -> Progress {
        Progress::new(Terminal::new())
    }

    fn bar(&self, name: &str, total: Option<usize>) -> Option<ProgressBar> {
        self.terminal.then(|| {
            let b = match total {
                Some(n) => ProgressBar::new(n as u64),
                None => ProgressBar::new_spinner(),
            };
            b.set_style(
                ProgressStyle::with_template("{prefix} [{bar:40}] {pos}/{len} {msg} {per_sec} ETA {eta}")
                    .expect("static template")
                    .progress_chars("=> "),
            );
            b.set_prefix(name.to_string());
            b
        })
    }
}

impl ProgressSink for Terminal {
    fn update(&self, task: &str, done: usize, total: Option<usize>, detail: &str) {
        let Ok(mut current) = self.current.lock() else { return };
        if current.as_ref().is_none_or(|t| t.name != task) {
            if let Some(bar) = current.take().and_then(|t| t.bar) {
                bar.finish_and_clear();
            }
            let now = Instant::now();
            *current = Some(Task {
                name: task.to_string(),
                bar: self.bar(task, total),
                started: now,
                last_line: now,
            });
        }
        let t = current.as_mut().expect("set above");
        match &t.bar {
            Some(b) => {
                if let Some(n) = total {
                    b.set_length(n as u64);
                }
                b.set_position(done as u64);
                b.set_message(detail.to_string());
            }
            None => {
                if t.last_line.elapsed().as_secs_f64() >= LINE_EVERY_S || Some(done) == total {
                    t.last_line = Instant::now();
                    let of = total.map(|n| format!("/{n}")).unwrap_or_default();
                    let detail = if detail.is_empty() { String::new() } else { format!(" {detail}") };
                    eprintln!("{task}: {done}{of}{detail} ({:.1} s)", t.started.elapsed().as_secs_f64());
                }
            }
        }
    }

    fn finish(&self, task: &str) {
        let Ok(mut current) = self.current.lock() else { return };
        if current.as_ref().is_some_and(|t| t.name == task)
            && let Some(bar) = current.take().and_then(|t| t.bar)
        {
            bar.finish_and_clear();
        }
    }

    fn note(&self, line: &str) {
        match self.current.lock().ok().as_ref().and_then(|c| c.as_ref()).and_then(|t| t.bar.as_ref()) {
            Some(bar) => bar.println(line),
            None => eprintln!("{line}"),
        }
    }
}
