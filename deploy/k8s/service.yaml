# The replicas behind one name; the ingress balances across its endpoints itself (by scene id).
apiVersion: v1
kind: Service
metadata:
  name: arealightd
  labels:
    app.kubernetes.io/name: arealightd
spec:
  selector:
    app.kubernetes.io/name: arealightd
  ports:
    - name: http
      port: 8080
      targetPort: http
