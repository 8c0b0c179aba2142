# arealightd replicas: one GPU each, all mounting the store (pvc.yaml), probed on /v1/health.
# The token comes from a Secret you create:
#   kubectl create secret generic arealight-token --from-literal=token="$(openssl rand -hex 32)"
apiVersion: apps/v1
kind: Deployment
metadata:
  name: arealightd
  labels:
    app.kubernetes.io/name: arealightd
spec:
  replicas: 2
  selector:
    matchLabels:
      app.kubernetes.io/name: arealightd
  template:
    metadata:
      labels:
        app.kubernetes.io/name: arealightd
      annotations:
        # For a Prometheus that scrapes annotated pods (the adapter reads arealight_queue_depth).
        prometheus.io/scrape: "true"
        prometheus.io/port: "8080"
        prometheus.io/path: /metrics
    spec:
      # SIGTERM drains: the listener closes, open streams end after their current frame, the
      # running frame finishes; a frame of even a large scene takes seconds, so 60 s is ample.
      terminationGracePeriodSeconds: 60
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
      containers:
        - name: arealightd
          image: arealight:0.1.0
          ports:
            - name: http
              containerPort: 8080
          env:
            - name: AREALIGHT_TOKEN
              valueFrom:
                secretKeyRef:
                  name: arealight-token
                  key: token
            - name: AREALIGHT_STORE
              value: /var/lib/arealight/store
            - name: AREALIGHT_REPLICA
              valueFrom:
                fieldRef:
                  fieldPath: metadata.name
            # The ingress passes the client's Host, probes and Prometheus the pod's address:
            # every route but /v1/health needs the token anyway.
            - name: AREALIGHT_ALLOW_HOST
              value: "*"
            - name: AREALIGHT_MAX_SCENES_MB
              value: "8192"
            # The most working memory one frame may need (a bigger request is 400). The render
            # thread holds one such working set per backend: the memory limit below covers the
            # scenes' budget plus two of them (tests/deploy/check_deploy.py checks it).
            - name: AREALIGHT_FRAME_MEMORY_MB
              value: "2048"
            - name: AREALIGHT_QUEUE
              value: "16"
            # The root file system is read-only: GL drivers keep their shader caches in /tmp.
            - name: XDG_CACHE_HOME
              value: /tmp/cache
            - name: __GL_SHADER_DISK_CACHE_PATH
              value: /tmp/nv
          resources:
            requests:
              cpu: "2"
              memory: 12Gi
            limits:
              memory: 16Gi
              nvidia.com/gpu: 1
          volumeMounts:
            - name: store
              mountPath: /var/lib/arealight/store
            - name: tmp
              mountPath: /tmp
          startupProbe:
            httpGet:
              path: /v1/health
              port: http
            periodSeconds: 2
            failureThreshold: 30
          readinessProbe:
            httpGet:
              path: /v1/health
              port: http
            periodSeconds: 5
            failureThreshold: 1
          livenessProbe:
            httpGet:
              path: /v1/health
              port: http
            periodSeconds: 10
            timeoutSeconds: 3
            failureThreshold: 3
          lifecycle:
            preStop:
              # Let the ingress drop this pod's endpoint before the listener closes.
              exec:
                command: ["sleep", "5"]
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: ["ALL"]
      volumes:
        - name: store
          persistentVolumeClaim:
            claimName: arealight-store
        - name: tmp
          emptyDir: {}
