# A rule for the Prometheus adapter (its config.yaml; with the Helm chart, under rules.custom):
# exposes arealight_queue_depth per pod through the custom metrics API, for hpa.yaml.
apiVersion: v1
kind: ConfigMap
metadata:
  name: prometheus-adapter
  namespace: monitoring
data:
  config.yaml: |
    rules:
      - seriesQuery: 'arealight_queue_depth{namespace!="",pod!=""}'
        resources:
          overrides:
            namespace: {resource: "namespace"}
            pod: {resource: "pod"}
        name:
          matches: "^arealight_queue_depth$"
          as: "arealight_queue_depth"
        metricsQuery: 'avg_over_time(<<.Series>>{<<.LabelMatchers>>}[1m])'
