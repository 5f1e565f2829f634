//! The TensorBoard adapter, driven through burn-train's `MetricLogger` trait as the learner
//! drives it, then read back by parsing the event file's TFRecord framing.

use std::sync::Arc;

use burn::train::logger::MetricLogger;
use burn::train::metric::store::{EpochSummary, MetricsUpdate, NumericMetricUpdate, Split};
use burn::train::metric::{
    MetricAttributes, MetricDefinition, MetricEntry, MetricId, NumericAttributes, NumericEntry,
    SerializedEntry,
};
use matmap_train::tensorboard::{TensorBoardLogger, event_files, read_event_file};

fn definition(name: &str) -> MetricDefinition {
    MetricDefinition {
        metric_id: MetricId::new(Arc::new(name.to_string())),
        name: Arc::new(name.to_string()),
        description: None,
        attributes: MetricAttributes::Numeric(NumericAttributes::default()),
    }
}

fn update(values: &[(&str, f64, f64)]) -> MetricsUpdate {
    let entries = values
        .iter()
        .map(|(name, batch, running)| {
            let entry = NumericEntry::Value(*batch);
            NumericMetricUpdate {
                entry: MetricEntry::new(
                    MetricId::new(Arc::new(name.to_string())),
                    SerializedEntry::new(format!("{batch}"), entry.serialize()),
                ),
                numeric_entry: Some(entry),
                running_entry: Some(NumericEntry::Value(*running)),
            }
        })
        .collect();
    MetricsUpdate::new(Vec::new(), entries)
}

#[test]
fn scalars_written_through_the_metric_logger_read_back_with_tags_and_steps() {
    let dir = tempfile::tempdir().unwrap();
    let tb_dir = dir.path().join("tb");
    let mut logger = TensorBoardLogger::new(&tb_dir).unwrap();
    logger.log_metric_definition(definition("Loss"));
    logger.log_metric_definition(definition("Learning Rate"));
    for epoch in 1..=2usize {
        for i in 0..3usize {
            let loss = 2.0 / (1 + (epoch - 1) * 3 + i) as f64;
            logger.log(
                update(&[("Loss", loss, loss + 0.5), ("Learning Rate", 1e-5, 1e-5)]),
                epoch,
                &Split::Train,
            );
        }
        logger.log_epoch_summary(EpochSummary::new(epoch, Split::Train));
        logger.log(update(&[("Loss", 0.25 * epoch as f64, 0.3 * epoch as f64)]), epoch, &Split::Valid);
        logger.log_epoch_summary(EpochSummary::new(epoch, Split::Valid));
    }
    // The in-memory side answers burn-train's queries.
    let read = logger.read_numeric("Loss", 2, &Split::Train).unwrap();
    assert_eq!(read.len(), 3);
    assert!((read[0].current() - 0.5).abs() < 1e-12);
    drop(logger);

    let files = event_files(&tb_dir).unwrap();
    assert_eq!(files.len(), 1, "{files:?}");
    let file = read_event_file(&files[0]).unwrap();
    assert_eq!(file.file_version.as_deref(), Some("brain.Event:2"));
    let series = |tag: &str| -> Vec<(i64, f32)> {
        file.scalars.iter().filter(|s| s.tag == tag).map(|s| (s.step, s.value)).collect()
    };
    let train_loss = series("train/loss");
    assert_eq!(train_loss.iter().map(|p| p.0).collect::<Vec<_>>(), vec![0, 1, 2, 3, 4, 5]);
    assert!((train_loss[4].1 - 2.0 / 5.0).abs() < 1e-6);
    assert_eq!(series("train/learning_rate").len(), 6);
    assert_eq!(series("valid/loss"), vec![(0, 0.25), (1, 0.5)]);
    // Epoch means: the last running value of each epoch, at step = epoch.
    let epoch_loss = series("train/epoch/loss");
    assert_eq!(epoch_loss.len(), 2);
    assert_eq!(epoch_loss[0].0, 1);
    assert!((epoch_loss[0].1 - (2.0 / 3.0 + 0.5)).abs() < 1e-6);
    assert!((series("valid/epoch/loss")[1].1 - 0.6).abs() < 1e-6);
    let times = series("train/epoch/time_s");
    assert_eq!(times.iter().map(|p| p.0).collect::<Vec<_>>(), vec![1, 2]);
    assert!(times.iter().all(|t| t.1 >= 0.0));
    assert!(file.scalars.iter().all(|s| s.wall_time > 1.6e9));
}

#[test]
fn a_second_logger_in_the_same_folder_gets_its_own_file() {
    let dir = tempfile::tempdir().unwrap();
    for run in 0..2 {
        let mut logger = TensorBoardLogger::new(dir.path()).unwrap();
        logger.scalar("fold/accuracy", 0.5 + run as f64 * 0.25, run);
    }
    let files = event_files(dir.path()).unwrap();
    assert_eq!(files.len(), 2);
    let mut values: Vec<f32> =
        files.iter().flat_map(|f| read_event_file(f).unwrap().scalars).map(|s| s.value).collect();
    values.sort_by(f32::total_cmp);
    assert_eq!(values, vec![0.5, 0.75]);
}

#[test]
fn an_unwritable_folder_is_an_error_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("not-a-dir");
    std::fs::write(&file, b"x").unwrap();
    let err = TensorBoardLogger::new(file.join("tb")).err().expect("must fail");
    assert!(err.to_string().contains("not-a-dir"), "{err}");
}
