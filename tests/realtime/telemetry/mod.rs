//! The telemetry HTTP server and the systemd notifier over real sockets.

mod http_server;
mod systemd_notifier;
