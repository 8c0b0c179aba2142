# Merge into the ingress-nginx controller's ConfigMap (its name and namespace depend on how the
# controller was installed; the Helm chart's default is shown). http-snippet adds the map that
# ingress.yaml's upstream-hash-by reads: the scene id of /v1/scenes/{id}/..., else the request id.
apiVersion: v1
kind: ConfigMap
metadata:
  name: ingress-nginx-controller
  namespace: ingress-nginx
data:
  http-snippet: |
    map $uri $scene_key {
      ~^/v1/scenes/(?<id>[^/]+) $id;
      default $request_id;
    }
