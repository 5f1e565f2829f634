//! Evaluation of maps against ground truth.

pub mod map;
