# More replicas when frames wait: the average of arealight_queue_depth (a gauge of /metrics) over
# the pods, served to the HPA by the Prometheus adapter (prometheus-adapter-rules.yaml).
apiVersion: autoscaling/v2
kind: HorizontalPodAutoscaler
metadata:
  name: arealightd
spec:
  scaleTargetRef:
    apiVersion: apps/v1
    kind: Deployment
    name: arealightd
  minReplicas: 2
  maxReplicas: 8
  metrics:
    - type: Pods
      pods:
        metric:
          name: arealight_queue_depth
        target:
          type: AverageValue
          averageValue: "4"
  behavior:
    scaleDown:
      # A replica that leaves hands its scenes to the next on the ring (reloaded from the store):
      # do not churn.
      stabilizationWindowSeconds: 300
