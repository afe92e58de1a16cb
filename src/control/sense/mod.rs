//! Sense: what the sensors say, filtered, checked and turned into the state the laws act on.
//!
//! The load cell's mass (`mass_filter`), the sway sensor's plausibility against the pendulum
//! model (`sway_monitor`), the two sway observers (`estimator` for the classic SSC law,
//! `modal_observer` for the two-degree-of-freedom one), the rotation-mode notch on the
//! observer's innovation (`notch`) and the first-order low-pass both the load cell and the
//! trolley acceleration use (`filter`). They belong together because each answers "what is
//! the crane doing" from noisy, late or lying readings, and none of them commands anything:
//! a law downstream trusts only what passed through here. The mode model they run
//! (`control::frequency`, `control::modal`) stays at the top of `control/`: the feedforward
//! and the laws share it.

pub mod estimator;
pub mod filter;
pub mod mass_filter;
pub mod modal_observer;
pub mod notch;
pub mod sway_monitor;
