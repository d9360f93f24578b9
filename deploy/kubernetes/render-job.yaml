# A render in parts as a Kubernetes Indexed Job (docs/distributed.md): pod K renders part K of
# N (`--part auto/N`: K is the JOB_COMPLETION_INDEX that Kubernetes sets) into the shared
# volume as /data/parts/part-K-of-N.exr. N is `completions`, and given again in the command
# (Kubernetes sets no count). A failed pod is retried (backoffLimitPerIndex) under its own
# index; the other parts are kept.
#
#   kubectl apply -f deploy/kubernetes/render-job.yaml
#   kubectl wait --for=condition=complete job/specula-render --timeout=24h
#   kubectl apply -f deploy/kubernetes/merge-job.yaml
#
# The image is one with specula on its PATH (for example a Debian image with the binary of
# `cargo build --release` and libembree3); the scene and its assets under /data/scene.
apiVersion: batch/v1
kind: Job
metadata:
  name: specula-render
spec:
  completionMode: Indexed
  completions: 16
  parallelism: 16
  backoffLimitPerIndex: 2
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: part
          image: registry.example/specula:latest
          command: ["specula"]
          args:
            - render
            - /data/scene/scene.toml
            - --part
            - auto/16
            - --threads
            - "1"
            - -q
            - -o
            - /data/parts/part-{K}-of-{N}.exr
          resources:
            requests:
              cpu: "1"
              memory: 1Gi
          volumeMounts:
            - name: data
              mountPath: /data
      volumes:
        - name: data
          persistentVolumeClaim:
            claimName: specula-data
