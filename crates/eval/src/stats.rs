//! Summary statistics of per-pair errors, computed as numpy does in TUM's scripts.

use serde::Serialize;

/// RMSE, mean, median, population standard deviation, min and max of a set of errors.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ErrorStats {
    pub rmse: f64,
    pub mean: f64,
    pub median: f64,
    pub std: f64,
    pub min: f64,
    pub max: f64,
}

impl ErrorStats {
    /// Statistics of `errors`; `None` for an empty slice.
    pub fn of(errors: &[f64]) -> Option<ErrorStats> {
        if errors.is_empty() {
            return None;
        }
        let n = errors.len() as f64;
        let mean = errors.iter().sum::<f64>() / n;
        let rmse = (errors.iter().map(|e| e * e).sum::<f64>() / n).sqrt();
        // numpy.std: ddof = 0.
        let std = (errors.iter().map(|e| (e - mean).powi(2)).sum::<f64>() / n).sqrt();
        let mut sorted = errors.to_vec();
        sorted.sort_by(f64::total_cmp);
        let m = sorted.len() / 2;
        // numpy.median averages the two middle values of an even count.
        let median = if sorted.len() % 2 == 1 { sorted[m] } else { 0.5 * (sorted[m - 1] + sorted[m]) };
        Some(ErrorStats { rmse, mean, median, std, min: sorted[0], max: sorted[sorted.len() - 1] })
    }

    /// The same statistics with every value multiplied by `k` (radians → degrees).
    pub fn scaled(self, k: f64) -> ErrorStats {
        ErrorStats {
            rmse: self.rmse * k,
            mean: self.mean * k,
            median: self.median * k,
            std: self.std * k,
            min: self.min * k,
            max: self.max * k,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_numpy_definitions() {
        let s = ErrorStats::of(&[3.0, 1.0, 4.0, 2.0]).unwrap();
        assert_eq!(s.mean, 2.5);
        assert_eq!(s.median, 2.5);
        assert_eq!(s.min, 1.0);
        assert_eq!(s.max, 4.0);
        assert!((s.rmse - (30.0f64 / 4.0).sqrt()).abs() < 1e-15);
        assert!((s.std - 1.25f64.sqrt()).abs() < 1e-15);
        assert_eq!(ErrorStats::of(&[5.0, 1.0, 2.0]).unwrap().median, 2.0);
        assert!(ErrorStats::of(&[]).is_none());
        assert_eq!(s.scaled(2.0).max, 8.0);
    }
}
