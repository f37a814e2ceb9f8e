# A Weld render split into parts as a Kubernetes Indexed Job: pod K (JOB_COMPLETION_INDEX)
# renders the K-th of `completions` contiguous ranges of the -i budget (`--part auto
# --parts N`: keep --parts equal to completions) into the shared volume, as
# /parts/part-K.exr and its state /parts/part-K.exr.state. A pod restarted after a failure
# resumes from its checkpoint. Then run merge-job.yaml.
#
#   kubectl apply -f deploy/kubernetes/pvc.yaml -f deploy/kubernetes/render-parts.yaml
#   kubectl wait --for=condition=complete job/weld-render --timeout=24h
#   kubectl apply -f deploy/kubernetes/merge-job.yaml
#
# The image must hold the weld binary (e.g. built from this repository with
# `cargo install --path .`).
apiVersion: batch/v1
kind: Job
metadata:
  name: weld-render
spec:
  completionMode: Indexed
  completions: 4
  parallelism: 4
  backoffLimit: 8
  template:
    spec:
      restartPolicy: OnFailure
      containers:
        - name: weld
          image: weld:latest
          command: ["/bin/sh", "-c"]
          args:
            - |
              OUT=/parts/part-$JOB_COMPLETION_INDEX.exr
              RESUME=""
              [ -f "$OUT.state" ] && RESUME="--resume $OUT.state"
              exec weld render cornell -a vcm -r 1024x1024 -i 4096 \
                --part auto --parts 4 --checkpoint "$OUT.state" $RESUME -o "$OUT"
          volumeMounts:
            - name: parts
              mountPath: /parts
      volumes:
        - name: parts
          persistentVolumeClaim:
            claimName: weld-parts
