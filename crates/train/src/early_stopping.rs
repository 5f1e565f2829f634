//! Early stopping of material training (`[early_stopping]` in a training config): stop when the
//! validation loss or accuracy has not improved by more than `min_delta` for `patience` epochs.
//!
//! The paper trains for a fixed 50 epochs (§IV-A); this is an option for other data. It plugs
//! into burn-train's `SupervisedTraining::early_stopping` as an [`EarlyStoppingStrategy`] and
//! reads the epoch's mean metric from burn-train's event store, exactly as burn-train's
//! `MetricEarlyStoppingStrategy` with `StoppingCondition::NoImprovementSince { n_epochs:
//! patience }` does; that strategy has no minimum improvement, hence this one, which adds
//! `min_delta` and is otherwise the same rule ([`Patience`]). The check runs after the epoch's
//! checkpoint is written, so the last epoch checkpoint is the last epoch trained.
//!
//! With `--resume` the strategy starts afresh at the resumed epoch: the metric history of the
//! earlier process lives only in its memory, so the first resumed epoch is the new best, and a
//! resumed run may train up to `patience` epochs more than an uninterrupted one would.

use burn::train::EarlyStoppingStrategy;
use burn::train::metric::store::{Aggregate, EventStoreClient, Split};
use burn::train::metric::{AccuracyMetric, LossMetric, Metric, MetricName};
use serde::{Deserialize, Serialize};

/// `[early_stopping]` of a training config.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EarlyStoppingConfig {
    /// Which validation metric to watch.
    pub metric: ValidMetric,
    /// Epochs without improvement after which training stops (at least 1).
    pub patience: usize,
    /// Smallest change that counts as an improvement (loss: a decrease, accuracy in percent as
    /// burn-train reports it: an increase); 0 counts any strict improvement.
    #[serde(default)]
    pub min_delta: f64,
}

/// A validation metric of material training, the epoch mean of burn-train's validation `Loss`
/// or `Accuracy`: watched by early stopping, and the `best_metric` that picks the kept epoch.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ValidMetric {
    ValidLoss,
    #[default]
    ValidAccuracy,
}

impl ValidMetric {
    /// Its column in `metrics.csv`.
    pub fn column(self) -> &'static str {
        match self {
            ValidMetric::ValidLoss => "valid/loss",
            ValidMetric::ValidAccuracy => "valid/accuracy",
        }
    }

    /// The config spelling.
    pub fn name(self) -> &'static str {
        match self {
            ValidMetric::ValidLoss => "valid_loss",
            ValidMetric::ValidAccuracy => "valid_accuracy",
        }
    }

    /// In words, for reports: `validation loss`, `validation accuracy`.
    pub fn label(self) -> &'static str {
        match self {
            ValidMetric::ValidLoss => "validation loss",
            ValidMetric::ValidAccuracy => "validation accuracy",
        }
    }

    pub fn higher_is_better(self) -> bool {
        matches!(self, ValidMetric::ValidAccuracy)
    }
}

impl EarlyStoppingConfig {
    /// Checks `patience >= 1` and a finite, non-negative `min_delta`.
    pub fn validate(&self) -> Result<(), String> {
        if self.patience == 0 {
            return Err("early_stopping.patience must be at least 1".into());
        }
        if !(self.min_delta.is_finite() && self.min_delta >= 0.0) {
            return Err(format!("early_stopping.min_delta must be finite and >= 0, got {}", self.min_delta));
        }
        Ok(())
    }

    /// The strategy for `SupervisedTraining::early_stopping`.
    pub fn init(&self) -> MinDeltaEarlyStopping {
        let (name, direction) = match self.metric {
            ValidMetric::ValidLoss => (LossMetric::new().name(), Better::Lower),
            ValidMetric::ValidAccuracy => (AccuracyMetric::new().name(), Better::Higher),
        };
        MinDeltaEarlyStopping {
            metric: name,
            patience: Patience::new(direction, self.patience, self.min_delta),
        }
    }
}

/// Which way a metric improves (burn-train's `Direction`, which is not `Debug`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Better {
    Lower,
    Higher,
}

/// The stopping rule on a sequence of per-epoch values: an epoch improves when its value beats
/// the best so far by more than `min_delta`; stop once `patience` epochs have passed since the
/// best one.
#[derive(Debug, Clone)]
pub struct Patience {
    direction: Better,
    patience: usize,
    min_delta: f64,
    best: Option<(usize, f64)>,
}

impl Patience {
    pub fn new(direction: Better, patience: usize, min_delta: f64) -> Self {
        Patience { direction, patience, min_delta, best: None }
    }

    /// Records epoch `epoch`'s value; true when training should stop after it.
    pub fn update(&mut self, epoch: usize, value: f64) -> bool {
        let improves = match self.best {
            None => !value.is_nan(),
            Some((_, best)) => match self.direction {
                Better::Lower => value < best - self.min_delta,
                Better::Higher => value > best + self.min_delta,
            },
        };
        if improves {
            self.best = Some((epoch, value));
            return false;
        }
        // A NaN first epoch has no best yet: count patience from before it.
        let since = self.best.map_or(0, |(e, _)| e);
        epoch.saturating_sub(since) >= self.patience
    }

    /// The best epoch and its value so far.
    pub fn best(&self) -> Option<(usize, f64)> {
        self.best
    }
}

/// [`Patience`] on a burn-train validation metric.
#[derive(Debug, Clone)]
pub struct MinDeltaEarlyStopping {
    metric: MetricName,
    patience: Patience,
}

impl EarlyStoppingStrategy for MinDeltaEarlyStopping {
    fn should_stop(&mut self, epoch: usize, store: &EventStoreClient) -> bool {
        match store.find_metric(&self.metric, epoch, Aggregate::Mean, &Split::Valid) {
            Some(value) => self.patience.update(epoch, value),
            // The metric is registered by `train_on`; without a value there is nothing to judge.
            None => false,
        }
    }
}

/// Stops material training after an epoch whose mean training loss is NaN or infinite (its
/// weights are then no longer finite either), and otherwise defers to `[early_stopping]` when
/// configured. The diverged epoch is shared with the training loop, which removes that epoch's
/// records and reports the divergence as an error, so a NaN model is never kept.
#[derive(Debug, Clone)]
pub struct DivergenceGuard {
    inner: Option<MinDeltaEarlyStopping>,
    loss: MetricName,
    diverged: std::sync::Arc<std::sync::atomic::AtomicUsize>,
}

impl DivergenceGuard {
    pub fn new(inner: Option<MinDeltaEarlyStopping>) -> Self {
        DivergenceGuard {
            inner,
            loss: LossMetric::new().name(),
            diverged: std::sync::Arc::new(std::sync::atomic::AtomicUsize::new(0)),
        }
    }

    /// The first epoch whose training loss was not finite (0: none).
    pub fn diverged_at(&self) -> Option<usize> {
        match self.diverged.load(std::sync::atomic::Ordering::SeqCst) {
            0 => None,
            e => Some(e),
        }
    }
}

impl EarlyStoppingStrategy for DivergenceGuard {
    fn should_stop(&mut self, epoch: usize, store: &EventStoreClient) -> bool {
        if let Some(loss) = store.find_metric(&self.loss, epoch, Aggregate::Mean, &Split::Train)
            && !loss.is_finite()
        {
            self.diverged.store(epoch, std::sync::atomic::Ordering::SeqCst);
            return true;
        }
        self.inner.as_mut().is_some_and(|s| s.should_stop(epoch, store))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stops_after_patience_epochs_without_an_improvement_above_min_delta() {
        let mut p = Patience::new(Better::Lower, 2, 0.1);
        assert!(!p.update(1, 1.0));
        assert!(!p.update(2, 0.95)); // better, but by less than min_delta
        assert!(!p.update(3, 0.5)); // new best
        assert!(!p.update(4, 0.45));
        assert!(p.update(5, 0.44));
        assert_eq!(p.best(), Some((3, 0.5)));

        let mut acc = Patience::new(Better::Higher, 1, 0.0);
        assert!(!acc.update(1, 50.0));
        assert!(!acc.update(2, 60.0));
        assert!(acc.update(3, 60.0)); // equal is no improvement
    }

    #[test]
    fn config_checks_and_metric_names() {
        let c: EarlyStoppingConfig = toml::from_str("metric = \"valid_accuracy\"\npatience = 3").unwrap();
        assert_eq!(c.min_delta, 0.0);
        assert!(c.validate().is_ok());
        assert_eq!(c.init().metric.as_str(), AccuracyMetric::new().name().as_str());
        let bad = EarlyStoppingConfig { metric: ValidMetric::ValidLoss, patience: 0, min_delta: 0.0 };
        assert!(bad.validate().unwrap_err().contains("patience"));
        let bad = EarlyStoppingConfig { metric: ValidMetric::ValidLoss, patience: 1, min_delta: -1.0 };
        assert!(bad.validate().unwrap_err().contains("min_delta"));
        assert!(toml::from_str::<EarlyStoppingConfig>("metric = \"train_loss\"\npatience = 1").is_err());
    }
}
