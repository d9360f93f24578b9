# The shared volume of the render's parts (docs/distributed.md): every pod of the Indexed Job
# writes its state here and the merge reads them all, so it must be ReadWriteMany (NFS, CephFS,
# a cloud file store).
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: specula-data
spec:
  accessModes: ["ReadWriteMany"]
  resources:
    requests:
      storage: 20Gi
