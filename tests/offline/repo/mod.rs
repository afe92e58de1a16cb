//! The repository against itself: the documentation's links and tables, the module layering,
//! the one conversion of the cycle period.

mod cycle_period;
mod docs;
mod layering;
