# A zedi survey as a Kubernetes Indexed Job: pod k (JOB_COMPLETION_INDEX, from 0) measures shard
# k+1 of N into /data/out/shard-(k+1). Set N in both `completions` and ZEDI_SHARDS. After it
# completes, run the merge Job below (docs/cluster.md). The image needs the zedi binary; the
# volume holds the catalog, the references and the mosaics, and receives the outputs.
apiVersion: batch/v1
kind: Job
metadata:
  name: zedi-survey
spec:
  completionMode: Indexed
  completions: 8
  parallelism: 8
  backoffLimitPerIndex: 2      # Kubernetes ≥ 1.29; retries one shard, not the whole job
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: zedi
          image: registry.example.org/zedi:0.1.0
          env:
            - name: ZEDI_SHARDS
              value: "8"
          command: ["/bin/sh", "-c"]
          args:
            # Exit 3 (some sites failed; the shard's outputs are complete and say which) is
            # mapped to success so that Kubernetes does not retry it; exit 4 (the folder is
            # busy) and 1 fail the pod and are retried (backoffLimitPerIndex).
            - >-
              i=$((JOB_COMPLETION_INDEX + 1));
              zedi --threads 2 survey /data/sites.toml /data/mosaics/*.laz
              --out /data/out/shard-$i --shard $i/$ZEDI_SHARDS --log-format json;
              rc=$?; if [ $rc -eq 3 ]; then exit 0; fi; exit $rc
          resources:
            requests: {cpu: "2", memory: 4Gi}
            limits: {memory: 4Gi}
          volumeMounts:
            - {name: data, mountPath: /data}
      volumes:
        - name: data
          persistentVolumeClaim: {claimName: zedi-survey-data}
---
# The merge, once zedi-survey has completed (e.g. `kubectl wait --for=condition=complete
# job/zedi-survey` then `kubectl apply` this document).
apiVersion: batch/v1
kind: Job
metadata:
  name: zedi-survey-merge
spec:
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: zedi
          image: registry.example.org/zedi:0.1.0
          command: ["/bin/sh", "-c"]
          args: ["exec zedi survey-merge /data/out/shard-* --out /data/out/all"]
          volumeMounts:
            - {name: data, mountPath: /data}
      volumes:
        - name: data
          persistentVolumeClaim: {claimName: zedi-survey-data}
