# A safeflight sweep as a Kubernetes Indexed Job: each pod flies one shard of the experiment
# (its JOB_COMPLETION_INDEX of SAFEFLIGHT_SHARDS, which must equal `completions`) into
# /results/<experiment>/shard-I-of-N on a shared volume. Build the image from the repository
# with examples/kubernetes/Dockerfile, push it where the cluster pulls from, then:
#
#   kubectl apply -f examples/kubernetes/sweep-job.yaml
#   kubectl wait --for=condition=complete job/safeflight-sweep --timeout=2h
#
# and merge the shards (from any pod that mounts the volume):
#
#   safeflight sweep merge /results/paper --out /results/paper/merged
#
# A pod that is evicted gets SIGTERM: it drops the runs in flight, writes its tables and exits
# 143; the retry (backoffLimitPerIndex) resumes the shard where it stopped.
apiVersion: batch/v1
kind: Job
metadata:
  name: safeflight-sweep
spec:
  completionMode: Indexed
  completions: 8
  parallelism: 8
  backoffLimitPerIndex: 3
  maxFailedIndexes: 1
  template:
    spec:
      restartPolicy: Never
      terminationGracePeriodSeconds: 60
      containers:
        - name: sweep
          image: safeflight:latest
          args: ["sweep", "/experiments/paper.ron", "--out", "/results/paper", "--jobs", "2",
                 "--progress-every", "60", "--no-wall-clock"]
          env:
            - name: SAFEFLIGHT_SHARDS
              value: "8" # = spec.completions
          resources:
            requests: { cpu: "2", memory: 512Mi }
            limits: { cpu: "2", memory: 1Gi }
          volumeMounts:
            - { name: results, mountPath: /results }
      volumes:
        - name: results
          persistentVolumeClaim:
            claimName: safeflight-results # a ReadWriteMany volume shared by the pods
