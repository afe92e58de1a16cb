# Load every dashboard JSON in /var/lib/grafana/dashboards (mounted from ../dashboards).
apiVersion: 1
providers:
  - name: antisway
    folder: antisway
    type: file
    disableDeletion: true
    allowUiUpdates: false
    options:
      path: /var/lib/grafana/dashboards
      foldersFromFilesStructure: false
