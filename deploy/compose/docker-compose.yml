# antisway demo stack: simulated crane PLC + daemon + Prometheus + Grafana.
#
#   cd deploy/compose && docker-compose up --build
#   Grafana    http://127.0.0.1:3000  (anonymous viewer; admin/admin to edit)
#   Prometheus http://127.0.0.1:9090
#   daemon     http://127.0.0.1:9187/metrics  /healthz  /readyz
#   sim PLC    127.0.0.1:5020 (Modbus TCP; e.g. mbpoll -m tcp -p 5020 -a 1 -r 101 -c 8 -t 4:float 127.0.0.1)
#
# Every port is published on loopback only. The daemon validates plc.address as an IP
# address (no DNS on the control path), so the simulator gets a fixed address on a private
# network.
services:
  antisway-sim:
    build:
      context: ../..
      dockerfile: Dockerfile
    image: antisway:dev
    command: ["sim"]
    environment:
      ANTISWAY__SIM__BIND: "0.0.0.0:5020"
    networks:
      crane:
        ipv4_address: 172.30.0.10
    ports:
      - "127.0.0.1:5020:5020"
    restart: unless-stopped

  antisway:
    image: antisway:dev
    command: ["run"]
    depends_on:
      - antisway-sim
    environment:
      ANTISWAY__PLC__ADDRESS: "172.30.0.10:5020"
      # Inside the container the endpoint must listen on all interfaces so Prometheus can
      # scrape it; the host port is still published on 127.0.0.1 only.
      ANTISWAY__TELEMETRY__BIND: "0.0.0.0:9187"
      ANTISWAY__TELEMETRY__LOG_FORMAT: "json"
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
      - antisway
    networks:
      - crane
    ports:
      - "127.0.0.1:9090:9090"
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
      - prometheus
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
