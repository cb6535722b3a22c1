# A sharded lightbake bake on Kubernetes (not tested here: no cluster; see README.md beside this).
# Assumes an image with `lightbake` on its PATH and a ReadWriteMany volume (NFS, CephFS, EFS...)
# holding the scene, mounted at /shared in every pod. Edit the three values marked EDIT: the
# shard count (completions, parallelism and the N of --shard), the scene and the bake flags
# (the same for every shard; the merge reads them from the parts).
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: lightbake-shared
spec:
  accessModes: [ReadWriteMany]
  resources:
    requests:
      storage: 20Gi
---
# The shards: one pod per index 0..N-1; JOB_COMPLETION_INDEX is the shard number.
apiVersion: batch/v1
kind: Job
metadata:
  name: lightbake-shards
spec:
  completionMode: Indexed
  completions: 4          # EDIT: N shards
  parallelism: 4          # as many at once as the cluster gives
  backoffLimit: 8         # a shard that fails is retried (its part is written whole or not at all)
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: shard
          image: lightbake:latest   # EDIT: your image with lightbake
          command: ["/bin/sh", "-c"]
          args:
            - |
              ck="/shared/checkpoints/${JOB_COMPLETION_INDEX}"
              resume=""
              # A retried pod goes on from its last pass
              [ -e "$ck/checkpoint-${JOB_COMPLETION_INDEX}-of-4.lbpart" ] && resume="--resume $ck"
              exec lightbake bake /shared/scene/level.glb -o /shared/parts \
                --shard "${JOB_COMPLETION_INDEX}/4" --checkpoint "$ck" $resume \
                --threads 8 --quiet --texels-per-unit 32 --samples 256
          # EDIT above: the scene, the N of --shard and of the checkpoint's name (= completions),
          # the bake flags.
          resources:
            requests: {cpu: "8", memory: 8Gi}
            limits: {memory: 8Gi}
          volumeMounts:
            - {name: shared, mountPath: /shared}
      volumes:
        - name: shared
          persistentVolumeClaim: {claimName: lightbake-shared}
---
# The merge: waits until every part is on the volume (each appears by a rename, whole), then
# finishes the bake into /shared/baked. Kubernetes has no job-to-job dependency; this wait, or
# `kubectl wait --for=condition=complete job/lightbake-shards` before applying it, stands in.
apiVersion: batch/v1
kind: Job
metadata:
  name: lightbake-merge
spec:
  backoffLimit: 2
  template:
    spec:
      restartPolicy: Never
      initContainers:
        - name: wait-for-parts
          image: lightbake:latest   # EDIT
          command: ["/bin/sh", "-c"]
          args:
            - >-
              until [ "$(ls /shared/parts/shard-*-of-4.lbpart 2>/dev/null | wc -l)" -eq 4 ];
              do sleep 15; done
          volumeMounts:
            - {name: shared, mountPath: /shared}
      containers:
        - name: merge
          image: lightbake:latest   # EDIT
          command: ["lightbake", "merge", "/shared/parts", "-o", "/shared/baked", "--threads", "8"]
          resources:
            requests: {cpu: "8", memory: 16Gi}
          volumeMounts:
            - {name: shared, mountPath: /shared}
      volumes:
        - name: shared
          persistentVolumeClaim: {claimName: lightbake-shared}
