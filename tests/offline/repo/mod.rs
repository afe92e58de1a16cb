//! The repository against itself: the documentation's links and tables, the module layering.

mod docs;
mod layering;
