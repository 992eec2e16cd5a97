# The fleet table once vical-fleet has completed (kubectl wait --for=condition=complete job/vical-fleet).
apiVersion: batch/v1
kind: Job
metadata:
  name: vical-fleet-merge
spec:
  completions: 1
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: vical
          image: vical:latest
          args: ["merge", "/data/out"]
          volumeMounts:
            - {name: data, mountPath: /data}
      volumes:
        - name: data
          persistentVolumeClaim: {claimName: vical-data}
