//! What ships: the Debian package, the Docker build stage, deploy/check.sh, the metric names
//! the dashboard, the alerts and the docs use.

mod check_script;
mod debian_package;
mod docker_build_stage;
mod exported_metrics;
