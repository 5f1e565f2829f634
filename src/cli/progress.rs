//! Progress for long work: a bar with ETA on a terminal, plain log lines otherwise (SPEC §6).

use std::io::IsTerminal;
use std::time::Instant;

use indicatif::{ProgressBar, ProgressStyle};

pub struct Progress {
    bar: Option<ProgressBar>,
    label: String,
    started: Instant,
    last_line: Instant,
}

impl Progress {
    pub fn new(label: &str, total: Option<usize>) -> Progress {
        let bar = std::io::stderr().is_terminal().then(|| {
            let b = match total {
                Some(n) => ProgressBar::new(n as u64),
                None => ProgressBar::new_spinner(),
            };
            b.set_style(
                ProgressStyle::with_template("{msg:>10} [{bar:40}] {pos}/{len} {per_sec} ETA {eta}")
                    .expect("static template")
                    .progress_chars("=> "),
            );
            b.set_message(label.to_string());
            b
        });
        Progress { bar, label: label.to_string(), started: Instant::now(), last_line: Instant::now() }
    }

    pub fn set(&mut self, done: usize, total: Option<usize>) {
        match &self.bar {
            Some(b) => b.set_position(done as u64),
            None => {
                if self.last_line.elapsed().as_secs_f64() >= 5.0 || Some(done) == total {
                    self.last_line = Instant::now();
                    let of = total.map(|t| format!("/{t}")).unwrap_or_default();
                    eprintln!("{}: {done}{of} ({:.1} s)", self.label, self.started.elapsed().as_secs_f64());
                }
            }
        }
    }

    pub fn finish(self) {
        if let Some(b) = self.bar {
            b.finish_and_clear();
        }
    }
}
