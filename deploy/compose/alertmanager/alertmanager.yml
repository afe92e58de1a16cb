# Alertmanager for the antisway demo stack: every alert to one webhook, grouped per crane.
# Validate: amtool check-config deploy/compose/alertmanager/alertmanager.yml
route:
  receiver: webhook
  group_by: [alertname, crane]
  group_wait: 10s
  group_interval: 1m
  repeat_interval: 4h
receivers:
  - name: webhook
    webhook_configs:
      - url: http://webhook:9099/
        send_resolved: true
