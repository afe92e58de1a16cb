//! The whole monitoring chain: a killed PLC to one page through Prometheus and Alertmanager.

mod prometheus_end_to_end;
