# Prometheus for the antisway demo stack (deploy/compose/docker-compose.yml).
# Validate: promtool check config deploy/compose/prometheus/prometheus.yml
global:
  # Sway periods are 7-15 s at quay-crane rope lengths; 1 s resolves them on the dashboard.
  scrape_interval: 1s
  scrape_timeout: 900ms
  evaluation_interval: 5s

rule_files:
  - alerts.yml

alerting:
  alertmanagers:
    - static_configs:
        - targets: ["alertmanager:9093"]

scrape_configs:
  # One target per daemon; `crane` names it in every alert and on the dashboard.
  - job_name: antisway
    metrics_path: /metrics
    static_configs:
      - targets: ["antisway:9187"]
        labels:
          crane: "sim-1"
  # The simulated PLC's own endpoint (demo only): scan time, connected clients.
  - job_name: antisway-sim
    metrics_path: /metrics
    static_configs:
      - targets: ["antisway-sim:9188"]
        labels:
          crane: "sim-1"
