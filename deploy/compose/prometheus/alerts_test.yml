# Unit tests for alerts.yml: promtool test rules deploy/compose/prometheus/alerts_test.yml
rule_files:
  - alerts.yml
evaluation_interval: 5s
tests:
  # The PLC goes away at t=1m: plc_connected drops, mode goes to fault; the loop keeps cycling.
  - interval: 5s
    input_series:
      - series: 'antisway_plc_connected{job="antisway",instance="d:9187"}'
        values: '1x11 0x24'
      - series: 'antisway_mode{job="antisway",instance="d:9187",mode="fault"}'
        values: '0x11 1x24'
      - series: 'antisway_mode{job="antisway",instance="d:9187",mode="active"}'
        values: '1x11 0x24'
      - series: 'antisway_cycles_total{job="antisway",instance="d:9187"}'
        values: '0+500x36'
      - series: 'up{job="antisway",instance="d:9187"}'
        values: '1x36'
    alert_rule_test:
      - eval_time: 55s
        alertname: AntiswayPlcDisconnected
        exp_alerts: []
      - eval_time: 55s
        alertname: AntiswayFault
        exp_alerts: []
      # 0 since t=60s; "for: 15s" -> firing at 75s.
      - eval_time: 80s
        alertname: AntiswayPlcDisconnected
        exp_alerts:
          - exp_labels: {severity: critical, job: antisway, instance: "d:9187"}
            exp_annotations:
              summary: "antisway on d:9187 has no Modbus connection to the PLC"
              description: "The daemon is in FAULT/bypass and retrying with backoff. Check the PLC, the network and plc.address."
      - eval_time: 80s
        alertname: AntiswayFault
        exp_alerts:
          - exp_labels: {severity: warning, job: antisway, instance: "d:9187", mode: fault}
            exp_annotations:
              summary: "antisway on d:9187 is in FAULT (bypass)"
              description: "Anti-sway is bypassed. The reason is in antisway_faults_total{reason} and in the daemon log."
      - eval_time: 80s
        alertname: AntiswayNotCycling
        exp_alerts: []

  # The loop stalls: the counter stops moving while the process still answers scrapes.
  - interval: 5s
    input_series:
      - series: 'antisway_cycles_total{job="antisway",instance="d:9187"}'
        values: '0+500x12 6000x30'
    alert_rule_test:
      - eval_time: 60s
        alertname: AntiswayNotCycling
        exp_alerts: []
      # rate over [1m] is 0 from t=2m; "for: 30s" -> firing by 2m30s.
      - eval_time: 155s
        alertname: AntiswayNotCycling
        exp_alerts:
          - exp_labels: {severity: critical, job: antisway, instance: "d:9187"}
            exp_annotations:
              summary: "antisway control loop on d:9187 is not cycling"
              description: "No control cycle completed in the last minute although the process answers scrapes. systemd's watchdog should restart it."

  # 2% of requests time out for 10 minutes.
  - interval: 15s
    input_series:
      - series: 'antisway_modbus_requests_total{job="antisway",instance="d:9187",op="read"}'
        values: '0+1500x60'
      - series: 'antisway_modbus_errors_total{job="antisway",instance="d:9187",kind="timeout"}'
        values: '0+30x60'
      - series: 'antisway_modbus_errors_total{job="antisway",instance="d:9187",kind="decode"}'
        values: '0x60'
    alert_rule_test:
      - eval_time: 12m
        alertname: AntiswayModbusErrors
        exp_alerts:
          - exp_labels: {severity: warning, instance: "d:9187", kind: timeout}
            exp_annotations:
              summary: "more than 1% of Modbus requests fail (timeout) on d:9187"
              description: "Sustained Modbus errors of kind timeout: check cabling, PLC load and plc.request_timeout_ms."
