//! Minimal raster drawing shared by the report figures (`matmap_train::report`) and the map
//! renderer (`matmap_mapping::topdown`): filled rectangles and text in an embedded
//! bitmap font, so no font file or plotting stack is needed at run time.

pub mod canvas;
pub mod font;
