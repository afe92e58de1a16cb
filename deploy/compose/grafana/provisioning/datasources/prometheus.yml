# Grafana datasource for the antisway demo stack.
apiVersion: 1
datasources:
  - name: Prometheus
    uid: antisway-prometheus
    type: prometheus
    access: proxy
    url: http://prometheus:9090
    isDefault: true
    editable: false
    jsonData:
      timeInterval: 1s
