//! The shipped deployment run for real: the alert routing through Alertmanager, the
//! recorder's state directory under the shipped units.

mod alert_routing;
mod recorder_state_dir;
