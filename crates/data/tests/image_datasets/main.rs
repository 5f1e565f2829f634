//! Readers, material mapping, splits and inspect of the image datasets (MINC-2500, FMD,
//! Washington RGB-D), on fixtures written in each dataset's exact layout into temporary folders.

mod fixtures;
mod fmd;
mod minc;
mod splits;
mod washington;
