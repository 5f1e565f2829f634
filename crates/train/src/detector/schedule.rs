//! The YOLOv5-like learning-rate schedule as a pure function of the iteration: a linear warm-up
//! from `warmup_start_factor` to 1 over `warmup_epochs`, multiplied by a cosine or linear decay
//! from 1 to `final_factor` over the whole run (YOLOv5 `train.py`: `lf` = `one_cycle` or linear,
//! warm-up by `np.interp`). YOLOv5 steps the decay per epoch; here it is continuous per
//! iteration. Being stateless, it needs no scheduler record: a resumed run recomputes the same
//! rate from the iteration number.

use super::config::{Decay, ScheduleConfig};

/// The factor of the peak learning rate at `iteration` (0-based) of a run of `total`
/// iterations, `per_epoch` of them per epoch.
pub fn lr_factor(config: &ScheduleConfig, iteration: usize, per_epoch: usize, total: usize) -> f64 {
    let t = iteration as f64 / total.max(1) as f64;
    let f = config.final_factor;
    let decay = match config.decay {
        Decay::Cosine => (1.0 - (std::f64::consts::PI * t).cos()) / 2.0 * (f - 1.0) + 1.0,
        Decay::Linear => (1.0 - t) * (1.0 - f) + f,
        Decay::Constant => 1.0,
    };
    let warmup = config.warmup_epochs * per_epoch as f64;
    let ramp = if (iteration as f64) < warmup {
        let w = config.warmup_start_factor;
        w + (1.0 - w) * iteration as f64 / warmup
    } else {
        1.0
    };
    decay * ramp
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn warm_up_then_cosine_to_the_final_factor() {
        let c = ScheduleConfig {
            warmup_epochs: 1.0,
            warmup_start_factor: 0.1,
            decay: Decay::Cosine,
            final_factor: 0.01,
        };
        // 10 epochs × 10 iterations.
        assert!((lr_factor(&c, 0, 10, 100) - 0.1).abs() < 1e-12);
        let mid_warmup = lr_factor(&c, 5, 10, 100);
        let decay5 = (1.0 - (std::f64::consts::PI * 0.05).cos()) / 2.0 * (0.01 - 1.0) + 1.0;
        assert!((mid_warmup - decay5 * 0.55).abs() < 1e-12);
        assert!((lr_factor(&c, 50, 10, 100) - (0.5 * (0.01 - 1.0) + 1.0)).abs() < 1e-12);
        assert!((lr_factor(&c, 100, 10, 100) - 0.01).abs() < 1e-12);
        let lin = ScheduleConfig { decay: Decay::Linear, warmup_epochs: 0.0, ..c.clone() };
        assert!((lr_factor(&lin, 25, 10, 100) - (0.75 * 0.99 + 0.01)).abs() < 1e-12);
        let flat = ScheduleConfig { decay: Decay::Constant, warmup_epochs: 0.0, ..c };
        assert_eq!(lr_factor(&flat, 77, 10, 100), 1.0);
    }
}
