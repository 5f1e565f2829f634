//! Test support: synthetic images and RGB-D sequences with exact ground truth.
#![allow(dead_code)]

pub mod room;
pub mod texture;
