//! Progress of long work, reported by the library crates and rendered by the caller: the
//! `matmap` binary draws it (a bar on a terminal, log lines otherwise); tests and embedders pass
//! [`NoProgress`] or their own sink. Library crates never print.

use std::fmt;
use std::sync::Arc;

/// Where long work reports how far it is. `task` names one piece of work (`synth sequence`,
/// `cafn-tiny epoch 2/4 train`); a sink shows one task at a time, and a new task ends the last.
pub trait ProgressSink: Send + Sync {
    /// `task` has done `done` of `total` items (`None`: unknown); `detail` is a short status
    /// (the running loss, say), or empty.
    fn update(&self, task: &str, done: usize, total: Option<usize>, detail: &str);
    /// `task` is over.
    fn finish(&self, task: &str);
    /// A line worth keeping in the log (an epoch's summary, a check's result).
    fn note(&self, line: &str);
}

/// A sink that shows nothing.
#[derive(Debug, Clone, Copy, Default)]
pub struct NoProgress;

impl ProgressSink for NoProgress {
    fn update(&self, _: &str, _: usize, _: Option<usize>, _: &str) {}
    fn finish(&self, _: &str) {}
    fn note(&self, _: &str) {}
}

/// A shared sink handle for option structs (`Clone`, `Debug`, [`NoProgress`] by default).
#[derive(Clone)]
pub struct Progress(pub Arc<dyn ProgressSink>);

impl Progress {
    pub fn new(sink: impl ProgressSink + 'static) -> Self {
        Progress(Arc::new(sink))
    }
}

impl Default for Progress {
    fn default() -> Self {
        Progress::new(NoProgress)
    }
}

impl fmt::Debug for Progress {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("Progress")
    }
}

impl std::ops::Deref for Progress {
    type Target = dyn ProgressSink;
    fn deref(&self) -> &Self::Target {
        &*self.0
    }
}
