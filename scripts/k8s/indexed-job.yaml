# bumpsweep on Kubernetes: an Indexed Job, one shard per completion index.
#
#   kubectl apply -f scripts/k8s/indexed-job.yaml
#
# bumpsweep reads JOB_COMPLETION_INDEX (0-based, set by Kubernetes) and
# JOB_COMPLETIONS (set below: keep it equal to spec.completions) and runs
# shard INDEX+1 of COMPLETIONS into the shared volume; all shards read as one
# dataset (results/summary/**/*.parquet). On pod deletion or the deadline
# Kubernetes sends SIGTERM and waits terminationGracePeriodSeconds: bumpsweep
# stops within a second, keeps every solved scenario as complete parts and
# exits 75; a retried index resumes (--resume) with nothing lost or
# duplicated. Two pods of one index cannot corrupt it: the second is refused
# by the shard's file lock (exit 2). Image and volume names are placeholders.
apiVersion: batch/v1
kind: Job
metadata:
  name: bumpsweep-overnight
spec:
  completionMode: Indexed
  completions: 8
  parallelism: 8
  backoffLimitPerIndex: 3        # a failed or evicted index is retried and resumes
  template:
    spec:
      restartPolicy: Never
      terminationGracePeriodSeconds: 30
      containers:
        - name: bumpsweep
          image: registry.example.org/bumpsweep:0.1.0   # an image with the bumpsweep binary on PATH
          command: ["bumpsweep", "run", "/sweeps/overnight-1m.toml", "--out", "/results/overnight",
                    "--resume", "--threads", "2", "--quiet"]
          env:
            - name: JOB_COMPLETIONS
              value: "8"                                  # = spec.completions
          resources:
            requests: { cpu: "2", memory: 2Gi }
            limits: { cpu: "2", memory: 4Gi }
          volumeMounts:
            - { name: sweeps, mountPath: /sweeps, readOnly: true }
            - { name: results, mountPath: /results }
      volumes:
        - name: sweeps
          configMap: { name: bumpsweep-sweeps }           # kubectl create configmap bumpsweep-sweeps --from-file=sweeps/
        - name: results
          persistentVolumeClaim: { claimName: bumpsweep-results }   # ReadWriteMany: every index writes into it
