# Prometheus for the antisway demo stack (deploy/compose/docker-compose.yml).
# Validate: promtool check config deploy/compose/prometheus/prometheus.yml
global:
  # Sway periods are 7-15 s at quay-crane rope lengths; 1 s resolves them on the dashboard.
  scrape_interval: 1s
  scrape_timeout: 900ms
  evaluation_interval: 5s

rule_files:
  - alerts.yml

scrape_configs:
  - job_name: antisway
    metrics_path: /metrics
    static_configs:
      - targets: ["antisway:9187"]
        labels:
          crane: "sim-1"
