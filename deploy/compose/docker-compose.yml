# antisway demo stack: simulated crane PLC + daemon + Prometheus + Alertmanager + Grafana.
#
#   cd deploy/compose && docker-compose up --build
#   Grafana      http://127.0.0.1:3000  (anonymous viewer; admin/admin to edit)
#   Prometheus   http://127.0.0.1:9090
#   Alertmanager http://127.0.0.1:9093  (notifications go to the `webhook` service: docker-compose logs -f webhook)
#   daemon       http://127.0.0.1:9187/metrics  /healthz  /readyz
#   sim PLC      127.0.0.1:5020 (Modbus TCP; the daemon's command, frequency and sway angle:
#                mbpoll -m tcp -p 5020 -a 1 -0 -r 100 -c 3 -t 4:float -B -1 127.0.0.1
#                its heartbeat and status word: mbpoll -m tcp -p 5020 -a 1 -0 -r 106 -c 2 -t 4 -1 127.0.0.1)
#                http://127.0.0.1:9188/metrics (the simulator's own: scan time, connected clients)
#
# Every port is published on loopback only. The daemon validates plc.address as an IP
# address (no DNS on the control path), so the simulator gets a fixed address on a private
# network. Logs: RUST_LOG is not set, so telemetry.log_level of the settings applies.
# Validate: docker-compose config -q (deploy/check.sh)

services:
  antisway-sim:
    build:
      context: ../..
      dockerfile: Dockerfile
    image: antisway:dev
    command: ["sim", "--metrics", "0.0.0.0:9188"]
    environment:
      ANTISWAY__SIM__BIND: "0.0.0.0:5020"
    healthcheck:
      test: ["CMD", "/usr/local/bin/antisway", "health", "--url", "http://127.0.0.1:9188/healthz"]
      interval: 10s
      timeout: 3s
      start_period: 5s
      retries: 3
    networks:
      crane:
        ipv4_address: 172.30.0.10
    ports:
      - "127.0.0.1:5020:5020"
      - "127.0.0.1:9188:9188"
    restart: unless-stopped

  antisway:
    image: antisway:dev
    command: ["run"]
    depends_on:
      antisway-sim:
        condition: service_healthy
    environment:
      ANTISWAY__PLC__ADDRESS: "172.30.0.10:5020"
      # Inside the container the endpoint must listen on all interfaces so Prometheus can
      # scrape it; the host port is still published on 127.0.0.1 only. `antisway health`
      # (the image's HEALTHCHECK) asks it on loopback.
      ANTISWAY__TELEMETRY__BIND: "0.0.0.0:9187"
      ANTISWAY__TELEMETRY__LOG_FORMAT: "json"
    healthcheck:
      test: ["CMD", "/usr/local/bin/antisway", "health"]
      interval: 10s
      timeout: 3s
      start_period: 10s
      retries: 3
    networks:
      crane:
        ipv4_address: 172.30.0.11
    ports:
      - "127.0.0.1:9187:9187"
    stop_signal: SIGTERM
    stop_grace_period: 5s
    restart: unless-stopped

  prometheus:
    image: prom/prometheus:v2.53.0
    command:
      - "--config.file=/etc/prometheus/prometheus.yml"
      - "--storage.tsdb.retention.time=2d"
    volumes:
      - ./prometheus/prometheus.yml:/etc/prometheus/prometheus.yml:ro
      - ./prometheus/alerts.yml:/etc/prometheus/alerts.yml:ro
    depends_on:
      antisway:
        condition: service_healthy
      alertmanager:
        condition: service_healthy
    healthcheck:
      test: ["CMD", "wget", "-q", "-O", "/dev/null", "http://127.0.0.1:9090/-/ready"]
      interval: 10s
      timeout: 3s
      retries: 3
    networks:
      - crane
    ports:
      - "127.0.0.1:9090:9090"
    restart: unless-stopped

  alertmanager:
    image: prom/alertmanager:v0.27.0
    command:
      - "--config.file=/etc/alertmanager/alertmanager.yml"
      - "--storage.path=/alertmanager"
    volumes:
      - ./alertmanager/alertmanager.yml:/etc/alertmanager/alertmanager.yml:ro
    depends_on:
      webhook:
        condition: service_started
    healthcheck:
      test: ["CMD", "wget", "-q", "-O", "/dev/null", "http://127.0.0.1:9093/-/ready"]
      interval: 10s
      timeout: 3s
      retries: 3
    networks:
      - crane
    ports:
      - "127.0.0.1:9093:9093"
    restart: unless-stopped

  # The demo's notification receiver: prints every Alertmanager webhook POST (JSON) to its
  # log. Point alertmanager.yml's webhook_configs at your own receiver on a real site.
  webhook:
    image: python:3.12-alpine
    command:
      - "python"
      - "-c"
      - |
        import http.server, sys
        class Hook(http.server.BaseHTTPRequestHandler):
            def do_POST(self):
                body = self.rfile.read(int(self.headers.get("Content-Length", 0)))
                print(body.decode(errors="replace"), flush=True)
                self.send_response(200)
                self.end_headers()
        http.server.HTTPServer(("0.0.0.0", 9099), Hook).serve_forever()
    networks:
      - crane
    restart: unless-stopped

  grafana:
    image: grafana/grafana:11.1.0
    environment:
      GF_AUTH_ANONYMOUS_ENABLED: "true"
      GF_AUTH_ANONYMOUS_ORG_ROLE: "Viewer"
      GF_SECURITY_ADMIN_PASSWORD: "admin"
      GF_DASHBOARDS_DEFAULT_HOME_DASHBOARD_PATH: "/var/lib/grafana/dashboards/antisway.json"
    volumes:
      - ./grafana/provisioning:/etc/grafana/provisioning:ro
      - ./grafana/dashboards:/var/lib/grafana/dashboards:ro
    depends_on:
      prometheus:
        condition: service_healthy
    healthcheck:
      test: ["CMD", "wget", "-q", "-O", "/dev/null", "http://127.0.0.1:3000/api/health"]
      interval: 10s
      timeout: 3s
      retries: 3
    networks:
      - crane
    ports:
      - "127.0.0.1:3000:3000"
    restart: unless-stopped

networks:
  crane:
    driver: bridge
    ipam:
      config:
        - subnet: 172.30.0.0/24
