# Alert rules for antisway (see docs/operations.md "Alerting" and README "Operations").
# Validate: promtool check rules deploy/compose/prometheus/alerts.yml
#           promtool test rules deploy/compose/prometheus/alerts_test.yml (every alert, firing and not)
# Every aggregation keeps job, crane and instance, so a notification says which crane.
# runbook_url: the alert's section of docs/runbook.md, as the .deb installs it (a site that
# serves the docs elsewhere rewrites the prefix: sed 's|file:///usr/share/doc/antisway/|...|').
groups:
  - name: antisway
    rules:
      - alert: AntiswayDown
        expr: up{job="antisway"} == 0
        for: 30s
        labels:
          severity: critical
        annotations:
          runbook_url: "file:///usr/share/doc/antisway/runbook.md#antiswaydown"
          summary: "antisway on {{ $labels.crane }} ({{ $labels.instance }}) is not scrapeable"
          description: "The daemon is down or its telemetry endpoint is unreachable. The PLC drives the trolley from the operator demand (no anti-sway)."

      - alert: AntiswayNotCycling
        expr: rate(antisway_cycles_total[1m]) == 0
        for: 30s
        labels:
          severity: critical
        annotations:
          runbook_url: "file:///usr/share/doc/antisway/runbook.md#antiswaynotcycling"
          summary: "antisway control loop on {{ $labels.crane }} ({{ $labels.instance }}) is not cycling"
          description: "No control cycle completed in the last minute although the process answers scrapes. systemd's watchdog should restart it."

      - alert: AntiswayFault
        expr: antisway_mode{mode="fault"} == 1
        for: 10s
        labels:
          severity: warning
        annotations:
          runbook_url: "file:///usr/share/doc/antisway/runbook.md#antiswayfault"
          summary: "antisway on {{ $labels.crane }} ({{ $labels.instance }}) is in FAULT (bypass)"
          description: "Anti-sway is bypassed. The reason is in antisway_faults_total{reason} and in the daemon log."

      # Short bypasses (a 200 ms stale read) end before AntiswayFault's 10 s: count episodes.
      - alert: AntiswayFaultsFrequent
        expr: sum by (job, crane, instance) (increase(antisway_faults_total[10m])) >= 3
        labels:
          severity: warning
        annotations:
          runbook_url: "file:///usr/share/doc/antisway/runbook.md#antiswayfaultsfrequent"
          summary: "antisway on {{ $labels.crane }} ({{ $labels.instance }}) entered FAULT {{ $value | printf \"%.0f\" }} times in 10 minutes"
          description: "Repeated short bypasses. sum by (reason) (increase(antisway_faults_total[10m])) names the cause: stale_input (PLC or network late), invalid_input (a sensor), plc_unreachable (link)."

      # for: 5s, shorter than AntiswayFault's 10 s: a PLC drop puts both in FAULT and
      # disconnected at once, and this alert must be firing before AntiswayFault is, so
      # Alertmanager's inhibit rule keeps the drop to one page (alertmanager.yml).
      - alert: AntiswayPlcDisconnected
        expr: antisway_plc_connected == 0
        for: 5s
        labels:
          severity: critical
        annotations:
          runbook_url: "file:///usr/share/doc/antisway/runbook.md#antiswayplcdisconnected"
          summary: "antisway on {{ $labels.crane }} ({{ $labels.instance }}) has no Modbus connection to the PLC"
          description: "The daemon is in FAULT/bypass and retrying with backoff. Check the PLC, the network and plc.address."

      - alert: AntiswayModbusErrors
        expr: sum by (job, crane, instance, kind) (rate(antisway_modbus_errors_total[5m])) / ignoring(kind) group_left sum by (job, crane, instance) (rate(antisway_modbus_requests_total[5m])) > 0.01
        for: 5m
        labels:
          severity: warning
        annotations:
          runbook_url: "file:///usr/share/doc/antisway/runbook.md#antiswaymodbuserrors"
          summary: "more than 1% of Modbus requests fail ({{ $labels.kind }}) on {{ $labels.crane }} ({{ $labels.instance }})"
          description: "Sustained Modbus errors of kind {{ $labels.kind }}: check cabling, PLC load and plc.request_timeout_ms."

      - alert: AntiswayReconnecting
        expr: increase(antisway_plc_reconnects_total[10m]) > 3
        labels:
          severity: warning
        annotations:
          runbook_url: "file:///usr/share/doc/antisway/runbook.md#antiswayreconnecting"
          summary: "antisway on {{ $labels.crane }} ({{ $labels.instance }}) reconnected to the PLC {{ $value | printf \"%.0f\" }} times in 10 minutes"
          description: "A flapping PLC connection: each drop is a bypass period."

      # A ratio, not "any overrun": a loaded 2-core host overruns a few cycles in 10^4 at
      # 100 Hz (17 in 36,000 measured) with no effect; 1% of cycles late is a real problem.
      - alert: AntiswayCycleOverruns
        expr: sum by (job, crane, instance) (increase(antisway_cycle_overruns_total[10m])) / sum by (job, crane, instance) (increase(antisway_cycles_total[10m])) > 0.01
        for: 5m
        labels:
          severity: warning
        annotations:
          runbook_url: "file:///usr/share/doc/antisway/runbook.md#antiswaycycleoverruns"
          summary: "{{ $value | humanizePercentage }} of antisway cycles overrun their period on {{ $labels.crane }} ({{ $labels.instance }})"
          description: "Cycles take longer than antisway_cycle_period_seconds; ticks are being skipped. Check host load or lengthen cycle.period_ms."

      - alert: AntiswayCycleLatencyHigh
        expr: histogram_quantile(0.99, sum by (job, crane, instance, le) (rate(antisway_cycle_duration_seconds_bucket[5m]))) > on(job, crane, instance) antisway_cycle_period_seconds
        for: 5m
        labels:
          severity: warning
        annotations:
          runbook_url: "file:///usr/share/doc/antisway/runbook.md#antiswaycyclelatencyhigh"
          summary: "antisway p99 cycle latency exceeds the cycle period on {{ $labels.crane }} ({{ $labels.instance }})"
          description: "p99 read->write latency is {{ $value | humanizeDuration }}."

      - alert: AntiswayInvalidInputs
        expr: sum by (job, crane, instance, signal) (rate(antisway_invalid_inputs_total[5m])) > 0
        for: 1m
        labels:
          severity: warning
        annotations:
          runbook_url: "file:///usr/share/doc/antisway/runbook.md#antiswayinvalidinputs"
          summary: "the PLC sends invalid {{ $labels.signal }} values to antisway on {{ $labels.crane }} ({{ $labels.instance }})"
          description: "Check the sensor and the register map entry for {{ $labels.signal }}."
      - alert: AntiswayModelOff
        expr: max by (job, crane, instance) (antisway_model_period_off_consecutive) >= 10
        labels:
          severity: warning
        annotations:
          runbook_url: "file:///usr/share/doc/antisway/runbook.md#antiswaymodeloff"
          summary: "antisway's sway model on {{ $labels.crane }} ({{ $labels.instance }}) was off by more than 2 % for {{ $value | printf \"%.0f\" }} moves in a row"
          description: "The free-sway period measured after each move differs from the model's (antisway_model_period_error_ratio). Record moves in SHADOW and run antisway calibrate (docs/commissioning.md)."

      # The flight recorder's directory: probed at start (antisway_recorder_writable 0: a
      # FAULT dump would be lost), and every failed write counted.
      - alert: AntiswayRecorderNotWriting
        expr: antisway_recorder_writable == 0 or sum by (job, crane, instance) (increase(antisway_recorder_write_errors_total[15m])) > 0
        labels:
          severity: warning
        annotations:
          runbook_url: "file:///usr/share/doc/antisway/runbook.md#antiswayrecordernotwriting"
          summary: "antisway on {{ $labels.crane }} ({{ $labels.instance }}) cannot write its flight recordings"
          description: "FAULT and SIGUSR1 dumps are lost. The daemon log names recorder.dir and the error (permission, missing volume, full disk)."

      # The safety faults of docs/safety.md: the command refused at the authority envelope,
      # and PLC inputs that disagree with each other. Each episode pages, short or not.
      - alert: AntiswayAuthorityExceeded
        expr: sum by (job, crane, instance) (increase(antisway_faults_total{reason="authority_exceeded"}[10m])) > 0
        labels:
          severity: critical
        annotations:
          runbook_url: "file:///usr/share/doc/antisway/runbook.md#antiswayauthorityexceeded"
          summary: "antisway on {{ $labels.crane }} ({{ $labels.instance }}) refused its own command at the authority envelope"
          description: "The trolley left the envelope around the operator's path: the PLC was handed back to the operator. Keep the flight recording of the FAULT and check the drive and the position and velocity signals."

      - alert: AntiswayInputsInconsistent
        expr: sum by (job, crane, instance) (increase(antisway_faults_total{reason="inconsistent_input"}[10m])) > 0
        labels:
          severity: critical
        annotations:
          runbook_url: "file:///usr/share/doc/antisway/runbook.md#antiswayinputsinconsistent"
          summary: "antisway on {{ $labels.crane }} ({{ $labels.instance }}) found PLC inputs that disagree with each other"
          description: "A sensor or the register map lies (position vs velocity vs drive). sum by (signal) (increase(antisway_inconsistent_inputs_total[10m])) names the signal."
