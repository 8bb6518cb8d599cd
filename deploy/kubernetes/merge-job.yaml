# Step 3 of a sharded clearroute bake on Kubernetes (README "Sharded bakes"): the merge, once
# bake-job.yaml is complete (kubectl wait --for=condition=complete job/clearroute-bake-tiles).
# It checks every shard, builds the levels above the shards' blocks, writes tileset.json and the
# routing graph and publishes /data/bake in one step; a shard missing, incomplete or from other
# inputs fails it (exit 3 or 9) with nothing written.
apiVersion: batch/v1
kind: Job
metadata:
  name: clearroute-bake-merge
  labels:
    app.kubernetes.io/name: clearroute-bake
    app.kubernetes.io/component: merge
spec:
  backoffLimit: 0
  template:
    metadata:
      labels:
        app.kubernetes.io/name: clearroute-bake
        app.kubernetes.io/component: merge
    spec:
      restartPolicy: Never
      containers:
        - name: merge
          image: clearroute-bake
          command: ["clearroute-bake", "merge", "--plan", "/data/plan.json", "--threads", "4", "--no-progress"]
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
