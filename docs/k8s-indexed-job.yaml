# Run scenarios/paper-table4.toml as a Kubernetes Indexed Job of 8 shards.
#
#   kubectl apply -f docs/k8s-indexed-job.yaml
#   # when done, copy the shard folders off the volume and
#   graspbench merge results/runs/paper-shard-* --out results/runs/paper-merged
#
# `--shard auto` reads JOB_COMPLETION_INDEX (set by Kubernetes for Indexed Jobs) and
# GRASPBENCH_SHARD_COUNT (set below; keep it equal to `completions`).
apiVersion: batch/v1
kind: Job
metadata:
  name: graspbench-paper-table4
spec:
  completionMode: Indexed
  completions: 8
  parallelism: 8
  backoffLimit: 2
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: graspbench
          # An image holding the repository with `cargo build --release` done in /graspbench.
          image: graspbench:latest
          workingDir: /graspbench
          env:
            - name: GRASPBENCH_SHARD_COUNT
              value: "8"
          command: ["/bin/sh", "-c"]
          args:
            - >-
              target/release/graspbench run scenarios/paper-table4.toml
              --grounding oracle --grasps oracle --shard auto --jobs 2
              --out results/runs/paper-shard-$(JOB_COMPLETION_INDEX)
          resources:
            requests: { cpu: "2", memory: 4Gi }
          volumeMounts:
            - { name: results, mountPath: /graspbench/results/runs }
      volumes:
        - name: results
          persistentVolumeClaim: { claimName: graspbench-results }
