# ingress-nginx routes by a consistent hash of the scene id: the variable $scene_key comes from
# the map that ingress-nginx-config.yaml adds to the controller's http block (the same map as
# docker/nginx/arealight.conf), and upstream-hash-by hashes on it (ingress-nginx's hashing is
# consistent: a replica that leaves moves only its own scenes).
apiVersion: networking.k8s.io/v1
kind: Ingress
metadata:
  name: arealightd
  annotations:
    nginx.ingress.kubernetes.io/upstream-hash-by: "$scene_key"
    nginx.ingress.kubernetes.io/proxy-body-size: 256m
    # Streams are long-lived multipart responses: no buffering, no read time-out between frames.
    nginx.ingress.kubernetes.io/proxy-buffering: "off"
    nginx.ingress.kubernetes.io/proxy-read-timeout: "3600"
    nginx.ingress.kubernetes.io/proxy-next-upstream: "error timeout http_502 http_503"
spec:
  ingressClassName: nginx
  rules:
    - host: arealight.example.com
      http:
        paths:
          - path: /
            pathType: Prefix
            backend:
              service:
                name: arealightd
                port:
                  name: http
