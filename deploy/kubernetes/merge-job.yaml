# The merge of the parts of deploy/kubernetes/render-job.yaml (docs/distributed.md), run once
# that Job is complete: every /data/parts/part-K-of-16.exr into /data/out/image.exr (and
# .png), the merged state beside it for a later --resume to more samples. A missing part makes
# it fail naming the slices that are missing.
apiVersion: batch/v1
kind: Job
metadata:
  name: specula-merge
spec:
  backoffLimit: 0
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: merge
          image: registry.example/specula:latest
          command: ["sh", "-c"]
          args:
            - >-
              mkdir -p /data/out &&
              specula merge /data/parts/part-*-of-16.exr -o /data/out/image.exr
              --state /data/out/state.exr --stats /data/out/merge.json &&
              specula merge /data/parts/part-*-of-16.exr -o /data/out/image.png -q
          resources:
            requests:
              cpu: "1"
              memory: 2Gi
          volumeMounts:
            - name: data
              mountPath: /data
      volumes:
        - name: data
          persistentVolumeClaim:
            claimName: specula-data
