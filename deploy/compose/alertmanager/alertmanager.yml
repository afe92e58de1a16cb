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
# One page per cause. A PLC drop puts the daemon in FAULT (bypass) as well: while
# AntiswayPlcDisconnected fires for a crane, its AntiswayFault and AntiswayFaultsFrequent
# are held back (alerts.yml gives the disconnect the shorter `for:`, so it is firing first).
# A daemon that cannot be scraped says nothing else that can be trusted: AntiswayDown holds
# back every other antisway alert of that crane.
inhibit_rules:
  - source_matchers: ['alertname="AntiswayPlcDisconnected"']
    target_matchers: ['alertname=~"AntiswayFault|AntiswayFaultsFrequent"']
    equal: [job, crane, instance]
  - source_matchers: ['alertname="AntiswayDown"']
    target_matchers: ['alertname=~"Antisway.+"', 'alertname!="AntiswayDown"']
    equal: [job, crane, instance]
