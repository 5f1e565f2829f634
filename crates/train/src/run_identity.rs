//! What a training run is, so that `--resume` continues only the run that wrote the epoch
//! records: the resolved configs (training, model, preprocessing) and a hash of the training and
//! validation samples. Every epoch record carries it in its check file
//! ([`crate::checkpointer`]); a resume whose identity differs names the keys that differ.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};
use serde_json::Value;

/// Config keys that may differ on resume: where the data lies (the data hash covers its
/// content), the pretrained file (read only at epoch 0) and the number of epochs (a run may be
/// extended; a schedule that depends on it follows the new count from the resumed epoch on).
const IGNORED: [&str; 3] = ["train.data.path", "train.init", "train.epochs"];

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunIdentity {
    /// The resolved configs, flattened: each leaf's dotted key and its value as JSON text (floats in
    /// their shortest exact form, so they compare exactly after a round trip through the file).
    pub config: BTreeMap<String, String>,
    /// SHA-256 over the training and validation samples (paths relative to the data folder, labels).
    pub data: String,
}

impl RunIdentity {
    /// `config` is any serialisable resolved config; the [`IGNORED`] keys are dropped from it.
    pub fn new(config: &impl Serialize, data: String) -> Self {
        let value = serde_json::to_value(config).expect("configs are plain data");
        let mut leaves = Vec::new();
        flatten("", &value, &mut leaves);
        let config = leaves.into_iter().filter(|(k, _)| !IGNORED.iter().any(|i| is_under(k, i))).collect();
        RunIdentity { config, data }
    }

    /// What differs between `self` (the records' run) and `now` (this run), one line per
    /// difference, at most `limit` lines (and a count of the rest); empty when they are the same.
    pub fn differences(&self, now: &RunIdentity, limit: usize) -> Vec<String> {
        let mut lines = Vec::new();
        if self.data != now.data {
            lines.push(format!(
                "the training data (hash {} in the records, {} now)",
                short(&self.data),
                short(&now.data)
            ));
        }
        let mut keys: Vec<&String> = self.config.keys().chain(now.config.keys()).collect();
        keys.sort();
        keys.dedup();
        for key in keys {
            let (was, is) = (self.config.get(key), now.config.get(key));
            if was != is {
                let show = |s: Option<&String>| s.cloned().unwrap_or_else(|| "absent".into());
                lines.push(format!("`{key}` (was {}, is {})", show(was), show(is)));
            }
        }
        if lines.len() > limit {
            let rest = lines.len() - limit;
            lines.truncate(limit);
            lines.push(format!("{rest} more"));
        }
        lines
    }
}

fn short(hash: &str) -> &str {
    &hash[..hash.len().min(12)]
}

/// Leaves of a JSON value as `dotted.key = value` pairs (arrays are leaves).
fn flatten(prefix: &str, value: &Value, out: &mut Vec<(String, String)>) {
    match value {
        Value::Object(map) => {
            for (k, v) in map {
                let key = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
                flatten(&key, v, out);
            }
        }
        other => out.push((prefix.to_string(), other.to_string())),
    }
}

/// Whether dotted `key` is `prefix` or lies under it.
fn is_under(key: &str, prefix: &str) -> bool {
    key == prefix || key.strip_prefix(prefix).is_some_and(|rest| rest.starts_with('.'))
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn differences_name_each_changed_key_and_ignore_paths() {
        let a = RunIdentity::new(
            &json!({"train": {"epochs": 5, "data": {"path": "/a"}, "optimizer": {"learning_rate": 0.001}}}),
            "abc".into(),
        );
        let same = RunIdentity::new(
            &json!({"train": {"epochs": 5, "data": {"path": "/moved"}, "optimizer": {"learning_rate": 0.001}}}),
            "abc".into(),
        );
        assert!(a.differences(&same, 10).is_empty());
        let b = RunIdentity::new(
            &json!({"train": {"epochs": 5, "data": {}, "optimizer": {"learning_rate": 0.01}, "seed": 3}}),
            "abd".into(),
        );
        let d = a.differences(&b, 10);
        assert_eq!(d.len(), 3, "{d:?}");
        assert!(d[0].contains("training data"), "{d:?}");
        assert!(
            d.iter().any(|l| l.contains("`train.optimizer.learning_rate` (was 0.001, is 0.01)")),
            "{d:?}"
        );
        assert!(d.iter().any(|l| l.contains("`train.seed` (was absent, is 3)")), "{d:?}");
        let d = a.differences(&b, 1);
        assert_eq!(d, vec![d[0].clone(), "2 more".to_string()]);
    }

    #[test]
    fn identity_round_trips_through_json_exactly() {
        // An f32 widened to f64 has digits a plain f64 parse does not reproduce.
        let a = RunIdentity::new(
            &json!({"model": {"arch": "cafn"}, "crops": [1, 2], "beta_2": 0.999f32 as f64}),
            "h".into(),
        );
        let back: RunIdentity = serde_json::from_str(&serde_json::to_string(&a).unwrap()).unwrap();
        assert_eq!(back, a);
        assert!(a.differences(&back, 8).is_empty());
    }
}
