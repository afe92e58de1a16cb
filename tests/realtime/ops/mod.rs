//! What an operator meets at run time: `antisway health`, start-up errors, the recorder and
//! the live page in a real browser, `antisway calibrate` on hostile input.

mod calibrate_hostile_input;
mod health_and_diagnostics;
mod recorder_and_live_page;
