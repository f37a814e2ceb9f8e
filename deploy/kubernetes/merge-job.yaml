# Merges the parts that render-parts.yaml wrote into the shared volume:
# /parts/part-*.exr.state -> /parts/merged.exr and /parts/merged.exr.state.
apiVersion: batch/v1
kind: Job
metadata:
  name: weld-merge
spec:
  backoffLimit: 2
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: weld
          image: weld:latest
          command: ["/bin/sh", "-c"]
          args:
            - exec weld merge /parts/part-*.exr.state -o /parts/merged.exr --state /parts/merged.exr.state
          volumeMounts:
            - name: parts
              mountPath: /parts
      volumes:
        - name: parts
          persistentVolumeClaim:
            claimName: weld-parts
