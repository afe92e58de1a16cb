//! Offline evaluation: the closed-loop runner that puts a controller in the loop with the
//! plant, the score of a run, and the controller variants compared by `antisway simulate`.

pub mod closed_loop;
pub mod score;
pub mod variant;
