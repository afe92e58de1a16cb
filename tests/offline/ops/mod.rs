//! Commissioning and configuration as an operator meets them: `antisway calibrate`, settings
//! refused before anything starts.

mod calibration;
mod calibration_coverage;
mod check_config;
mod conflicting_settings;
mod swing_period_factors;
