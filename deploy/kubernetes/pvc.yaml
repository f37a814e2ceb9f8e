# The volume the parts and the merge share: ReadWriteMany, so that the pods of the
# Indexed Job can run on several nodes (a storage class that offers it: NFS, CephFS, ...).
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: weld-parts
spec:
  accessModes: ["ReadWriteMany"]
  resources:
    requests:
      storage: 10Gi
