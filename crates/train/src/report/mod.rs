//! Reports in the paper's table layouts (Tables I and II), as Markdown and CSV, and figures.

pub mod confusion;
pub mod tables;

// The drawing primitives moved to matmap-data so the map renderer shares them.
pub use matmap_data::raster::{canvas, font};
