# Step 1 of a sharded clearroute bake on Kubernetes (README "Sharded bakes"): the plan. Every pod
# of the three Jobs mounts the same ReadWriteMany volume at /data, holding the inputs
# (/data/inputs) and receiving the plan, the shard work directories (/data/bake.shards/I) and the
# bake (/data/bake). The image is one with clearroute-bake on PATH, built from this repository
# (scripts/setup, cmake --install). --shards must equal bake-job.yaml's completions.
apiVersion: batch/v1
kind: Job
metadata:
  name: clearroute-bake-plan
  labels:
    app.kubernetes.io/name: clearroute-bake
    app.kubernetes.io/component: plan
spec:
  backoffLimit: 0
  template:
    metadata:
      labels:
        app.kubernetes.io/name: clearroute-bake
        app.kubernetes.io/component: plan
    spec:
      restartPolicy: Never
      containers:
        - name: plan
          image: clearroute-bake
          command: ["clearroute-bake", "plan",
                    "--dem", "/data/inputs/dem.tif", "--roads", "/data/inputs/roads.osm.pbf",
                    "--shards", "4", "--bake-dir", "/data/bake", "--out", "/data/plan.json"]
          volumeMounts:
            - name: bake-data
              mountPath: /data
      volumes:
        - name: bake-data
          persistentVolumeClaim:
            claimName: clearroute-bake-data
