# Unit tests for alerts.yml: promtool test rules deploy/compose/prometheus/alerts_test.yml
# Every alert has a case where it fires and one where it does not; the expected labels
# carry job and crane (the aggregations keep them).
rule_files:
  - alerts.yml
evaluation_interval: 5s
tests:
  # The PLC goes away at t=1m: plc_connected drops, mode goes to fault; the loop keeps
  # cycling, the daemon stays scrapeable, one fault episode is not "frequent".
  - interval: 5s
    input_series:
      - series: 'antisway_plc_connected{job="antisway",instance="d:9187",crane="sts01"}'
        values: '1x11 0x24'
      - series: 'antisway_mode{job="antisway",instance="d:9187",crane="sts01",mode="fault"}'
        values: '0x11 1x24'
      - series: 'antisway_mode{job="antisway",instance="d:9187",crane="sts01",mode="active"}'
        values: '1x11 0x24'
      - series: 'antisway_faults_total{job="antisway",instance="d:9187",crane="sts01",reason="plc_unreachable"}'
        values: '0x11 1x24'
      - series: 'antisway_cycles_total{job="antisway",instance="d:9187",crane="sts01"}'
        values: '0+500x36'
      - series: 'up{job="antisway",instance="d:9187",crane="sts01"}'
        values: '1x36'
    alert_rule_test:
      - eval_time: 55s
        alertname: AntiswayPlcDisconnected
        exp_alerts: []
      - eval_time: 55s
        alertname: AntiswayFault
        exp_alerts: []
      # 0 since t=60s; "for: 5s" -> firing at 65s, before AntiswayFault (10 s), which
      # Alertmanager then holds back (inhibit_rules; tests/realtime/deploy/alert_routing.rs).
      - eval_time: 80s
        alertname: AntiswayPlcDisconnected
        exp_alerts:
          - exp_labels: {severity: critical, job: antisway, instance: "d:9187", crane: sts01}
            exp_annotations:
              runbook_url: "file:///usr/share/doc/antisway/runbook.md#antiswayplcdisconnected"
              summary: "antisway on sts01 (d:9187) has no Modbus connection to the PLC"
              description: "The daemon is in FAULT/bypass and retrying with backoff. Check the PLC, the network and plc.address."
      - eval_time: 80s
        alertname: AntiswayFault
        exp_alerts:
          - exp_labels: {severity: warning, job: antisway, instance: "d:9187", crane: sts01, mode: fault}
            exp_annotations:
              runbook_url: "file:///usr/share/doc/antisway/runbook.md#antiswayfault"
              summary: "antisway on sts01 (d:9187) is in FAULT (bypass)"
              description: "Anti-sway is bypassed. The reason is in antisway_faults_total{reason} and in the daemon log."
      - eval_time: 80s
        alertname: AntiswayNotCycling
        exp_alerts: []
      - eval_time: 160s
        alertname: AntiswayFaultsFrequent
        exp_alerts: []
      - eval_time: 160s
        alertname: AntiswayDown
        exp_alerts: []

  # The loop stalls: the counter stops moving while the process still answers scrapes.
  - interval: 5s
    input_series:
      - series: 'antisway_cycles_total{job="antisway",instance="d:9187",crane="sts01"}'
        values: '0+500x12 6000x30'
    alert_rule_test:
      - eval_time: 60s
        alertname: AntiswayNotCycling
        exp_alerts: []
      # rate over [1m] is 0 from t=2m; "for: 30s" -> firing by 2m30s.
      - eval_time: 155s
        alertname: AntiswayNotCycling
        exp_alerts:
          - exp_labels: {severity: critical, job: antisway, instance: "d:9187", crane: sts01}
            exp_annotations:
              runbook_url: "file:///usr/share/doc/antisway/runbook.md#antiswaynotcycling"
              summary: "antisway control loop on sts01 (d:9187) is not cycling"
              description: "No control cycle completed in the last minute although the process answers scrapes. systemd's watchdog should restart it."

  # The daemon dies at t=1m: the scrape fails.
  - interval: 5s
    input_series:
      - series: 'up{job="antisway",instance="d:9187",crane="sts01"}'
        values: '1x11 0x24'
    alert_rule_test:
      - eval_time: 80s
        alertname: AntiswayDown
        exp_alerts: []
      # 0 since t=60s; "for: 30s" -> firing at 90s.
      - eval_time: 95s
        alertname: AntiswayDown
        exp_alerts:
          - exp_labels: {severity: critical, job: antisway, instance: "d:9187", crane: sts01}
            exp_annotations:
              runbook_url: "file:///usr/share/doc/antisway/runbook.md#antiswaydown"
              summary: "antisway on sts01 (d:9187) is not scrapeable"
              description: "The daemon is down or its telemetry endpoint is unreachable. The PLC drives the trolley from the operator demand (no anti-sway)."

  # Six 200 ms stale-input bypasses in six minutes (sts01): each is over before a scrape
  # sees mode="fault", so only the episode count tells. Two in ten minutes (sts02) is quiet.
  - interval: 1m
    input_series:
      - series: 'antisway_faults_total{job="antisway",instance="d:9187",crane="sts01",reason="stale_input"}'
        values: '0 1 2 3 4 5 6 6 6 6'
      - series: 'antisway_mode{job="antisway",instance="d:9187",crane="sts01",mode="fault"}'
        values: '0x9'
      - series: 'antisway_faults_total{job="antisway",instance="e:9187",crane="sts02",reason="stale_input"}'
        values: '0 1 1 2 2 2 2 2 2 2'
    alert_rule_test:
      - eval_time: 1m
        alertname: AntiswayFaultsFrequent
        exp_alerts: []
      - eval_time: 6m
        alertname: AntiswayFault
        exp_alerts: []
      - eval_time: 6m
        alertname: AntiswayFaultsFrequent
        exp_alerts:
          - exp_labels: {severity: warning, job: antisway, instance: "d:9187", crane: sts01}
            exp_annotations:
              runbook_url: "file:///usr/share/doc/antisway/runbook.md#antiswayfaultsfrequent"
              summary: "antisway on sts01 (d:9187) entered FAULT 6 times in 10 minutes"
              description: "Repeated short bypasses. sum by (reason) (increase(antisway_faults_total[10m])) names the cause: stale_input (PLC or network late), invalid_input (a sensor), plc_unreachable (link)."

  # 2% of requests time out for 10 minutes on sts01; 0.5% on sts02 stays quiet.
  - interval: 15s
    input_series:
      - series: 'antisway_modbus_requests_total{job="antisway",instance="d:9187",crane="sts01",op="read"}'
        values: '0+1500x60'
      - series: 'antisway_modbus_errors_total{job="antisway",instance="d:9187",crane="sts01",kind="timeout"}'
        values: '0+30x60'
      - series: 'antisway_modbus_errors_total{job="antisway",instance="d:9187",crane="sts01",kind="decode"}'
        values: '0x60'
      - series: 'antisway_modbus_requests_total{job="antisway",instance="e:9187",crane="sts02",op="read"}'
        values: '0+1500x60'
      - series: 'antisway_modbus_errors_total{job="antisway",instance="e:9187",crane="sts02",kind="timeout"}'
        values: '0+7x60'
    alert_rule_test:
      - eval_time: 3m
        alertname: AntiswayModbusErrors
        exp_alerts: []
      - eval_time: 12m
        alertname: AntiswayModbusErrors
        exp_alerts:
          - exp_labels: {severity: warning, job: antisway, instance: "d:9187", crane: sts01, kind: timeout}
            exp_annotations:
              runbook_url: "file:///usr/share/doc/antisway/runbook.md#antiswaymodbuserrors"
              summary: "more than 1% of Modbus requests fail (timeout) on sts01 (d:9187)"
              description: "Sustained Modbus errors of kind timeout: check cabling, PLC load and plc.request_timeout_ms."

  # A flapping link: 5 reconnects in 10 minutes (sts01) fires; 2 (sts02) does not.
  - interval: 1m
    input_series:
      - series: 'antisway_plc_reconnects_total{job="antisway",instance="d:9187",crane="sts01"}'
        values: '0 1 2 3 4 5 5 5'
      - series: 'antisway_plc_reconnects_total{job="antisway",instance="e:9187",crane="sts02"}'
        values: '0 1 1 2 2 2 2 2'
    alert_rule_test:
      - eval_time: 2m
        alertname: AntiswayReconnecting
        exp_alerts: []
      - eval_time: 6m
        alertname: AntiswayReconnecting
        exp_alerts:
          - exp_labels: {severity: warning, job: antisway, instance: "d:9187", crane: sts01}
            exp_annotations:
              runbook_url: "file:///usr/share/doc/antisway/runbook.md#antiswayreconnecting"
              summary: "antisway on sts01 (d:9187) reconnected to the PLC 5 times in 10 minutes"
              description: "A flapping PLC connection: each drop is a bypass period."

  # 100 Hz. sts01: 1 overrun per 1500 cycles (0.07%, what a loaded 2-core host shows: the
  # old "any overrun" rule fired on it). sts02: 3% of the cycles overrun.
  - interval: 15s
    input_series:
      - series: 'antisway_cycles_total{job="antisway",instance="d:9187",crane="sts01"}'
        values: '0+1500x60'
      - series: 'antisway_cycle_overruns_total{job="antisway",instance="d:9187",crane="sts01"}'
        values: '0+1x60'
      - series: 'antisway_cycles_total{job="antisway",instance="e:9187",crane="sts02"}'
        values: '0+1500x60'
      - series: 'antisway_cycle_overruns_total{job="antisway",instance="e:9187",crane="sts02"}'
        values: '0+45x60'
    alert_rule_test:
      - eval_time: 4m
        alertname: AntiswayCycleOverruns
        exp_alerts: []
      - eval_time: 12m
        alertname: AntiswayCycleOverruns
        exp_alerts:
          - exp_labels: {severity: warning, job: antisway, instance: "e:9187", crane: sts02}
            exp_annotations:
              runbook_url: "file:///usr/share/doc/antisway/runbook.md#antiswaycycleoverruns"
              summary: "3% of antisway cycles overrun their period on sts02 (e:9187)"
              description: "Cycles take longer than antisway_cycle_period_seconds; ticks are being skipped. Check host load or lengthen cycle.period_ms."

  # Period 10 ms. sts01's cycles all take < 5 ms; sts02's all 10-20 ms.
  - interval: 15s
    input_series:
      - series: 'antisway_cycle_period_seconds{job="antisway",instance="d:9187",crane="sts01"}'
        values: '0.01x40'
      - series: 'antisway_cycle_duration_seconds_bucket{job="antisway",instance="d:9187",crane="sts01",le="0.005"}'
        values: '0+1500x40'
      - series: 'antisway_cycle_duration_seconds_bucket{job="antisway",instance="d:9187",crane="sts01",le="0.01"}'
        values: '0+1500x40'
      - series: 'antisway_cycle_duration_seconds_bucket{job="antisway",instance="d:9187",crane="sts01",le="0.02"}'
        values: '0+1500x40'
      - series: 'antisway_cycle_duration_seconds_bucket{job="antisway",instance="d:9187",crane="sts01",le="+Inf"}'
        values: '0+1500x40'
      - series: 'antisway_cycle_period_seconds{job="antisway",instance="e:9187",crane="sts02"}'
        values: '0.01x40'
      - series: 'antisway_cycle_duration_seconds_bucket{job="antisway",instance="e:9187",crane="sts02",le="0.005"}'
        values: '0x40'
      - series: 'antisway_cycle_duration_seconds_bucket{job="antisway",instance="e:9187",crane="sts02",le="0.01"}'
        values: '0x40'
      - series: 'antisway_cycle_duration_seconds_bucket{job="antisway",instance="e:9187",crane="sts02",le="0.02"}'
        values: '0+1500x40'
      - series: 'antisway_cycle_duration_seconds_bucket{job="antisway",instance="e:9187",crane="sts02",le="+Inf"}'
        values: '0+1500x40'
    alert_rule_test:
      - eval_time: 2m
        alertname: AntiswayCycleLatencyHigh
        exp_alerts: []
      - eval_time: 9m
        alertname: AntiswayCycleLatencyHigh
        exp_alerts:
          - exp_labels: {severity: warning, job: antisway, instance: "e:9187", crane: sts02}
            exp_annotations:
              runbook_url: "file:///usr/share/doc/antisway/runbook.md#antiswaycyclelatencyhigh"
              summary: "antisway p99 cycle latency exceeds the cycle period on sts02 (e:9187)"
              description: "p99 read->write latency is 19.9ms."

  # The sway sensor sends garbage (sway_angle counted every cycle); mass is fine.
  - interval: 15s
    input_series:
      - series: 'antisway_invalid_inputs_total{job="antisway",instance="d:9187",crane="sts01",signal="sway_angle"}'
        values: '0x8 0+50x12'
      - series: 'antisway_invalid_inputs_total{job="antisway",instance="d:9187",crane="sts01",signal="mass"}'
        values: '0x20'
    alert_rule_test:
      - eval_time: 100s
        alertname: AntiswayInvalidInputs
        exp_alerts: []
      - eval_time: 4m
        alertname: AntiswayInvalidInputs
        exp_alerts:
          - exp_labels: {severity: warning, job: antisway, instance: "d:9187", crane: sts01, signal: sway_angle}
            exp_annotations:
              runbook_url: "file:///usr/share/doc/antisway/runbook.md#antiswayinvalidinputs"
              summary: "the PLC sends invalid sway_angle values to antisway on sts01 (d:9187)"
              description: "Check the sensor and the register map entry for sway_angle."

  # The model check: sts01's model is off on every move from the 3rd on (10 in a row by
  # the 12th); sts02 is off on 9 moves, then one within 2 % resets the count.
  - interval: 1m
    input_series:
      - series: 'antisway_model_period_off_consecutive{job="antisway",instance="d:9187",crane="sts01"}'
        values: '0 0 1 2 3 4 5 6 7 8 9 10 11 12'
      - series: 'antisway_model_period_off_consecutive{job="antisway",instance="e:9187",crane="sts02"}'
        values: '1 2 3 4 5 6 7 8 9 0 1 2 3 4'
    alert_rule_test:
      - eval_time: 10m
        alertname: AntiswayModelOff
        exp_alerts: []
      - eval_time: 12m
        alertname: AntiswayModelOff
        exp_alerts:
          - exp_labels: {severity: warning, job: antisway, instance: "d:9187", crane: sts01}
            exp_annotations:
              runbook_url: "file:///usr/share/doc/antisway/runbook.md#antiswaymodeloff"
              summary: "antisway's sway model on sts01 (d:9187) was off by more than 2 % for 11 moves in a row"
              description: "The free-sway period measured after each move differs from the model's (antisway_model_period_error_ratio). Record moves in SHADOW and run antisway calibrate (docs/commissioning.md)."

  # The recorder: sts01 starts with a directory it cannot write (writable 0, no write
  # yet); sts02's dumps fail from t=5m (a full disk); sts03 writes fine.
  - interval: 1m
    input_series:
      - series: 'antisway_recorder_writable{job="antisway",instance="d:9187",crane="sts01"}'
        values: '0x20'
      - series: 'antisway_recorder_write_errors_total{job="antisway",instance="d:9187",crane="sts01"}'
        values: '0x20'
      - series: 'antisway_recorder_writable{job="antisway",instance="e:9187",crane="sts02"}'
        values: '1x4 0x15'
      - series: 'antisway_recorder_write_errors_total{job="antisway",instance="e:9187",crane="sts02"}'
        values: '0x4 1x15'
      - series: 'antisway_recorder_writable{job="antisway",instance="f:9187",crane="sts03"}'
        values: '1x20'
      - series: 'antisway_recorder_write_errors_total{job="antisway",instance="f:9187",crane="sts03"}'
        values: '0x20'
    alert_rule_test:
      - eval_time: 3m
        alertname: AntiswayRecorderNotWriting
        exp_alerts:
          - exp_labels: {severity: warning, job: antisway, instance: "d:9187", crane: sts01}
            exp_annotations:
              runbook_url: "file:///usr/share/doc/antisway/runbook.md#antiswayrecordernotwriting"
              summary: "antisway on sts01 (d:9187) cannot write its flight recordings"
              description: "FAULT and SIGUSR1 dumps are lost. The daemon log names recorder.dir and the error (permission, missing volume, full disk)."
      - eval_time: 8m
        alertname: AntiswayRecorderNotWriting
        exp_alerts:
          - exp_labels: {severity: warning, job: antisway, instance: "d:9187", crane: sts01}
            exp_annotations:
              runbook_url: "file:///usr/share/doc/antisway/runbook.md#antiswayrecordernotwriting"
              summary: "antisway on sts01 (d:9187) cannot write its flight recordings"
              description: "FAULT and SIGUSR1 dumps are lost. The daemon log names recorder.dir and the error (permission, missing volume, full disk)."
          - exp_labels: {severity: warning, job: antisway, instance: "e:9187", crane: sts02}
            exp_annotations:
              runbook_url: "file:///usr/share/doc/antisway/runbook.md#antiswayrecordernotwriting"
              summary: "antisway on sts02 (e:9187) cannot write its flight recordings"
              description: "FAULT and SIGUSR1 dumps are lost. The daemon log names recorder.dir and the error (permission, missing volume, full disk)."

  - interval: 1m
    input_series:
      - series: 'antisway_recorder_writable{job="antisway",instance="f:9187",crane="sts03"}'
        values: '1x20'
      - series: 'antisway_recorder_write_errors_total{job="antisway",instance="f:9187",crane="sts03"}'
        values: '0x20'
    alert_rule_test:
      - eval_time: 10m
        alertname: AntiswayRecorderNotWriting
        exp_alerts: []

  # The safety faults: one authority_exceeded episode on sts01 at t=3m, one
  # inconsistent_input episode on sts02 at t=4m; both page at once and stay for the 10
  # minutes of the window. Other reasons on sts03 page neither.
  - interval: 1m
    input_series:
      - series: 'antisway_faults_total{job="antisway",instance="d:9187",crane="sts01",reason="authority_exceeded"}'
        values: '0x2 1x20'
      - series: 'antisway_faults_total{job="antisway",instance="e:9187",crane="sts02",reason="inconsistent_input"}'
        values: '0x3 1x20'
      - series: 'antisway_faults_total{job="antisway",instance="f:9187",crane="sts03",reason="stale_input"}'
        values: '0 1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20'
      - series: 'antisway_faults_total{job="antisway",instance="f:9187",crane="sts03",reason="authority_exceeded"}'
        values: '0x20'
      - series: 'antisway_faults_total{job="antisway",instance="f:9187",crane="sts03",reason="inconsistent_input"}'
        values: '0x20'
    alert_rule_test:
      - eval_time: 2m
        alertname: AntiswayAuthorityExceeded
        exp_alerts: []
      - eval_time: 2m
        alertname: AntiswayInputsInconsistent
        exp_alerts: []
      - eval_time: 5m
        alertname: AntiswayAuthorityExceeded
        exp_alerts:
          - exp_labels: {severity: critical, job: antisway, instance: "d:9187", crane: sts01}
            exp_annotations:
              runbook_url: "file:///usr/share/doc/antisway/runbook.md#antiswayauthorityexceeded"
              summary: "antisway on sts01 (d:9187) refused its own command at the authority envelope"
              description: "The trolley left the envelope around the operator's path: the PLC was handed back to the operator. Keep the flight recording of the FAULT and check the drive and the position and velocity signals."
      - eval_time: 5m
        alertname: AntiswayInputsInconsistent
        exp_alerts:
          - exp_labels: {severity: critical, job: antisway, instance: "e:9187", crane: sts02}
            exp_annotations:
              runbook_url: "file:///usr/share/doc/antisway/runbook.md#antiswayinputsinconsistent"
              summary: "antisway on sts02 (e:9187) found PLC inputs that disagree with each other"
              description: "A sensor or the register map lies (position vs velocity vs drive). sum by (signal) (increase(antisway_inconsistent_inputs_total[10m])) names the signal."
