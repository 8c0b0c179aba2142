# The scene store every replica mounts: ReadWriteMany (NFS, CephFS, EFS, Filestore...), since all
# replicas read and write it; flock() must work on it (writes are serialized by DIR/lock).
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: arealight-store
spec:
  accessModes:
    - ReadWriteMany
  resources:
    requests:
      storage: 50Gi
