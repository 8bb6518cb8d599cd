# Step 2 of a sharded clearroute bake on Kubernetes (README "Sharded bakes"): the shards, as one
# Indexed Job. Kubernetes gives each pod its index in JOB_COMPLETION_INDEX (0 .. completions - 1),
# which is the shard; completions must equal the plan's --shards (plan-job.yaml). A pod that fails
# is retried (up to backoffLimit pods in all) and its shard bakes again from scratch; the Job is complete
# when every index has succeeded. Then merge-job.yaml.
apiVersion: batch/v1
kind: Job
metadata:
  name: clearroute-bake-tiles
  labels:
    app.kubernetes.io/name: clearroute-bake
    app.kubernetes.io/component: tiles
spec:
  completionMode: Indexed
  completions: 4
  parallelism: 4
  backoffLimit: 4
  template:
    metadata:
      labels:
        app.kubernetes.io/name: clearroute-bake
        app.kubernetes.io/component: tiles
    spec:
      restartPolicy: Never
      containers:
        - name: tiles
          image: clearroute-bake
          command: ["sh", "-c",
                    "exec clearroute-bake tiles --plan /data/plan.json --shard \"$JOB_COMPLETION_INDEX\" --threads 4 --no-progress"]
          resources:
            requests:
              cpu: "4"
              memory: 4Gi
          volumeMounts:
            - name: bake-data
              mountPath: /data
      volumes:
        - name: bake-data
          persistentVolumeClaim:
            claimName: clearroute-bake-data
