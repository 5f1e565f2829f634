//! Minimal raster drawing shared by the report figures (`matmap_train::report`, `eval map
//! --plot`) and the map renderer (`matmap_mapping::topdown`): filled rectangles, lines and text in
//! an embedded bitmap font, a heat map and a bar chart, so no font file or plotting stack is
//! needed at run time.

pub mod bars;
pub mod canvas;
pub mod font;
pub mod heatmap;
