# boresim with the embedded SQLite store: one replica (SQLite has one writer; the file lives on a PersistentVolume).
#   kubectl create secret generic boresim-api-keys --from-literal=write=KEY1,KEY2 --from-literal=read=KEY3  # optional
#   kubectl apply -f deploy/k8s/sqlite.yaml
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: boresim-data
  labels: {app.kubernetes.io/name: boresim}
spec:
  accessModes: ["ReadWriteOnce"]
  resources:
    requests:
      storage: 10Gi
---
apiVersion: apps/v1
kind: Deployment
metadata:
  name: boresim
  labels: {app.kubernetes.io/name: boresim}
spec:
  replicas: 1                      # exactly one: the server owns its SQLite file (it re-queues running work at start)
  strategy:
    type: Recreate                 # never two pods on one file, even during a rollout
  selector:
    matchLabels: {app.kubernetes.io/name: boresim}
  template:
    metadata:
      labels: {app.kubernetes.io/name: boresim}
    spec:
      terminationGracePeriodSeconds: 45   # > BORESIM_SHUTDOWN_GRACE_SECS
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
        seccompProfile: {type: RuntimeDefault}
      containers:
        - name: boresim
          image: boresim:latest
          args: ["serve"]
          ports:
            - {name: http, containerPort: 8080}
          env:
            - {name: BORESIM_ADDR, value: "0.0.0.0:8080"}
            - {name: BORESIM_DATA_DIR, value: /data}
            - {name: BORESIM_WORKER_THREADS, value: "2"}
            - {name: BORESIM_SYNC_THREADS, value: "2"}
            - {name: BORESIM_SHUTDOWN_GRACE_SECS, value: "30"}
            - {name: BORESIM_LOG_FORMAT, value: json}
            - name: BORESIM_API_KEYS          # write keys (comma-separated); absent Secret = open API
              valueFrom:
                secretKeyRef: {name: boresim-api-keys, key: write, optional: true}
            - name: BORESIM_READ_KEYS         # read keys: with them set, GETs under /v1/ need a key too
              valueFrom:
                secretKeyRef: {name: boresim-api-keys, key: read, optional: true}
          startupProbe:                       # migrations and the start-up re-queue may take a while
            httpGet: {path: /healthz, port: http}
            periodSeconds: 2
            failureThreshold: 60
          readinessProbe:
            httpGet: {path: /readyz, port: http}
            periodSeconds: 5
            failureThreshold: 3
          livenessProbe:
            httpGet: {path: /healthz, port: http}
            periodSeconds: 10
            failureThreshold: 3
          resources:
            requests: {cpu: "2", memory: 1Gi}
            limits: {cpu: "2", memory: 4Gi}
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities: {drop: ["ALL"]}
          volumeMounts:
            - {name: data, mountPath: /data}
            - {name: tmp, mountPath: /tmp}   # the root filesystem is read-only; SQLite and uploads spill to /tmp
      volumes:
        - name: data
          persistentVolumeClaim:
            claimName: boresim-data
        - name: tmp
          emptyDir: {sizeLimit: 1Gi}
---
apiVersion: v1
kind: Service
metadata:
  name: boresim
  labels: {app.kubernetes.io/name: boresim}
spec:
  selector: {app.kubernetes.io/name: boresim}
  ports:
    - {name: http, port: 80, targetPort: http}
