# A vical batch of 4 shards as an Indexed Job: pod i runs `vical batch --shard i/4` into the shared
# volume. The manifest and the datasets are on that volume too (/data). See ../README.md.
apiVersion: batch/v1
kind: Job
metadata:
  name: vical-fleet
spec:
  completionMode: Indexed
  completions: 4
  parallelism: 4
  backoffLimitPerIndex: 2
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: vical
          image: vical:latest
          command: ["sh", "-c"]
          # 4: the shard ran, some datasets failed (each recorded): the index succeeded.
          args: ["vical batch --manifest /data/fleet.yaml --out /data/out --shard $JOB_COMPLETION_INDEX/4 --jobs 2 --quiet || [ $? -eq 4 ]"]
          resources:
            requests: {cpu: "2", memory: 2Gi}
          volumeMounts:
            - {name: data, mountPath: /data}
      volumes:
        - name: data
          persistentVolumeClaim: {claimName: vical-data}
