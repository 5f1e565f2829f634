//! Pending BatchNorm statistics. Burn keeps a BatchNorm's running mean and variance in a
//! `RunningState`: a training forward stores its new value as a per-thread pending update that
//! the next training forward merges, and module visitors — records, Burnpack saving, `valid()` —
//! read only the merged value. Taken right after a training step, a checkpoint or a validation
//! snapshot would therefore miss that step's statistics update, and a resumed run would start
//! from statistics one update behind the uninterrupted run's. `sync_running_stats` merges the
//! pending updates first; it is idempotent and changes nothing when none is pending.

use super::backbone::CspDarknet;
use super::bottleneck::Bottleneck;
use super::c3::C3;
use super::conv::Conv;
use super::model::Yolo;
use super::neck::Pan;
use super::sppf::Sppf;

impl Conv {
    /// Merges the pending BatchNorm statistics update of this thread.
    pub fn sync_running_stats(&self) {
        self.bn.running_mean.value_sync();
        self.bn.running_var.value_sync();
    }
}

impl Bottleneck {
    /// See [`Conv::sync_running_stats`].
    pub fn sync_running_stats(&self) {
        self.cv1.sync_running_stats();
        self.cv2.sync_running_stats();
    }
}

impl C3 {
    /// See [`Conv::sync_running_stats`].
    pub fn sync_running_stats(&self) {
        for conv in [&self.cv1, &self.cv2, &self.cv3] {
            conv.sync_running_stats();
        }
        self.m.iter().for_each(Bottleneck::sync_running_stats);
    }
}

impl Sppf {
    /// See [`Conv::sync_running_stats`].
    pub fn sync_running_stats(&self) {
        self.cv1.sync_running_stats();
        self.cv2.sync_running_stats();
    }
}

impl CspDarknet {
    /// See [`Conv::sync_running_stats`].
    pub fn sync_running_stats(&self) {
        for conv in [&self.stem, &self.down2, &self.down3, &self.down4, &self.down5] {
            conv.sync_running_stats();
        }
        for c3 in [&self.c3_2, &self.c3_3, &self.c3_4, &self.c3_5] {
            c3.sync_running_stats();
        }
        self.sppf.sync_running_stats();
    }
}

impl Pan {
    /// See [`Conv::sync_running_stats`].
    pub fn sync_running_stats(&self) {
        for conv in [&self.lateral5, &self.lateral4, &self.down3, &self.down4] {
            conv.sync_running_stats();
        }
        for c3 in [&self.td4, &self.td3, &self.bu4, &self.bu5] {
            c3.sync_running_stats();
        }
    }
}

impl Yolo {
    /// Merges every pending BatchNorm statistics update (the `Detect` head has no BatchNorm), so
    /// that records, saved weights and `valid()` snapshots hold the statistics of the last
    /// training step. Call it on the training thread after the last step before saving.
    pub fn sync_running_stats(&self) {
        self.backbone.sync_running_stats();
        self.neck.sync_running_stats();
    }
}

#[cfg(test)]
mod tests {
    use burn::module::Module;
    use burn::tensor::{Device, Distribution, Tensor};

    use super::super::config::YoloConfig;

    #[test]
    fn a_saved_record_holds_the_last_training_steps_statistics() {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/model");
        let mut c = YoloConfig::load(root.join("yolo-tiny.toml")).unwrap();
        c.input_size = 32;
        let device = Device::flex().autodiff();
        let model = c.init(&device);
        let stem_mean =
            |m: &super::Yolo| m.backbone.stem.bn.running_mean.value().into_data().try_to_vec::<f32>();
        let before = stem_mean(&model);
        let _ = model.forward(Tensor::random([2, 3, 32, 32], Distribution::Default, &device).add_scalar(1.0));
        // The update is pending: a record taken now would still hold the initial zeros.
        assert_eq!(stem_mean(&model), before);
        model.sync_running_stats();
        let after = stem_mean(&model);
        assert_ne!(after, before);
        let record_mean = model.clone().into_record();
        let restored = c.init(&device).load_record(record_mean);
        assert_eq!(stem_mean(&restored), after);
    }
}
