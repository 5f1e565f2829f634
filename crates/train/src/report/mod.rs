//! Reports in the paper's table layouts (Tables I and II), as Markdown and CSV, and figures.

pub mod canvas;
pub mod confusion;
pub mod font;
pub mod tables;
