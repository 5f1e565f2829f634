//! Classification metrics, defined once (docs/evaluation.md): overall accuracy, per-class accuracy (recall,
//! the paper's Tables I–II), macro F1 and the confusion matrix; over folds, mean ± std.

use serde::{Deserialize, Serialize};

/// Confusion counts: `counts[truth][prediction]`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Confusion {
    pub classes: Vec<String>,
    pub counts: Vec<Vec<u64>>,
}

impl Confusion {
    pub fn new(classes: Vec<String>) -> Self {
        let n = classes.len();
        Confusion { classes, counts: vec![vec![0; n]; n] }
    }

    /// Records one sample; indices outside the class list are ignored (they cannot be scored).
    pub fn add(&mut self, truth: usize, prediction: usize) {
        if truth < self.counts.len() && prediction < self.counts.len() {
            self.counts[truth][prediction] += 1;
        }
    }

    pub fn merge(&mut self, other: &Confusion) {
        for (r, o) in self.counts.iter_mut().zip(&other.counts) {
            for (a, b) in r.iter_mut().zip(o) {
                *a += b;
            }
        }
    }

    pub fn total(&self) -> u64 {
        self.counts.iter().flatten().sum()
    }

    pub fn support(&self, class: usize) -> u64 {
        self.counts[class].iter().sum()
    }

    /// Fraction of all samples predicted correctly.
    pub fn accuracy(&self) -> f64 {
        let correct: u64 = (0..self.counts.len()).map(|i| self.counts[i][i]).sum();
        ratio(correct, self.total())
    }

    /// Per-class accuracy = recall = TP / (TP + FN); `None` for a class with no samples.
    pub fn class_accuracy(&self, class: usize) -> Option<f64> {
        let s = self.support(class);
        (s > 0).then(|| self.counts[class][class] as f64 / s as f64)
    }

    pub fn precision(&self, class: usize) -> Option<f64> {
        let predicted: u64 = self.counts.iter().map(|r| r[class]).sum();
        (predicted > 0).then(|| self.counts[class][class] as f64 / predicted as f64)
    }

    /// Macro F1 over the classes that have samples (precision of a never-predicted class is 0).
    pub fn macro_f1(&self) -> f64 {
        let f1: Vec<f64> = (0..self.counts.len())
            .filter(|&c| self.support(c) > 0)
            .map(|c| {
                let r = self.class_accuracy(c).unwrap_or(0.0);
                let p = self.precision(c).unwrap_or(0.0);
                if p + r > 0.0 { 2.0 * p * r / (p + r) } else { 0.0 }
            })
            .collect();
        if f1.is_empty() { 0.0 } else { f1.iter().sum::<f64>() / f1.len() as f64 }
    }
}

fn ratio(a: u64, b: u64) -> f64 {
    if b == 0 { 0.0 } else { a as f64 / b as f64 }
}

/// Mean and (sample, n − 1) standard deviation of values over folds.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct MeanStd {
    pub mean: f64,
    pub std: f64,
    pub n: usize,
}

impl MeanStd {
    pub fn of(values: &[f64]) -> Option<MeanStd> {
        if values.is_empty() {
            return None;
        }
        let n = values.len();
        let mean = values.iter().sum::<f64>() / n as f64;
        let var =
            if n > 1 { values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64 } else { 0.0 };
        Some(MeanStd { mean, std: var.sqrt(), n })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn metrics_on_a_hand_made_confusion() {
        let mut c = Confusion::new(vec!["a".into(), "b".into(), "c".into()]);
        // a: 3 right, 1 as b; b: 2 right; c: never seen, predicted once for b.
        for (t, p) in [(0, 0), (0, 0), (0, 0), (0, 1), (1, 1), (1, 1), (1, 2)] {
            c.add(t, p);
        }
        assert_eq!(c.total(), 7);
        assert!((c.accuracy() - 5.0 / 7.0).abs() < 1e-12);
        assert_eq!(c.class_accuracy(0), Some(0.75));
        assert_eq!(c.class_accuracy(1), Some(2.0 / 3.0));
        assert_eq!(c.class_accuracy(2), None);
        // F1(a) = 2·1·0.75/1.75, F1(b) = 2·(2/3)·(2/3)/(4/3) = 2/3; c has no support.
        let f1 = (2.0 * 0.75 / 1.75 + 2.0 / 3.0) / 2.0;
        assert!((c.macro_f1() - f1).abs() < 1e-12);
        let s = MeanStd::of(&[0.5, 0.7, 0.9]).unwrap();
        assert!((s.mean - 0.7).abs() < 1e-12 && (s.std - 0.2).abs() < 1e-12);
    }
}
