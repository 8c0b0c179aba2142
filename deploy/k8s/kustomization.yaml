# kubectl apply -k deploy/k8s  (after creating the Secret arealight-token; the two ConfigMaps are
# for ingress-nginx and the Prometheus adapter and go where those are installed)
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
resources:
  - pvc.yaml
  - deployment.yaml
  - service.yaml
  - ingress.yaml
  - hpa.yaml
