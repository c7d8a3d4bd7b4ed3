# boresim scaled out on PostgreSQL: API servers and worker processes share one queue (claims with
# FOR UPDATE SKIP LOCKED; a dead worker's leases expire and its jobs and parts return to the queue).
# PostgreSQL itself is not part of this file (use a managed instance or an operator); put its URL in the Secret.
#   kubectl create secret generic boresim-api-keys --from-literal=write=KEY1,KEY2 --from-literal=read=KEY3  # optional
#   kubectl apply -f deploy/k8s/postgres.yaml
apiVersion: v1
kind: Secret
metadata:
  name: boresim-database
  labels: {app.kubernetes.io/name: boresim-pg}
type: Opaque
stringData:
  url: postgres://boresim:change-me@postgres:5432/boresim
---
apiVersion: apps/v1
kind: Deployment
metadata:
  name: boresim-api
  labels: {app.kubernetes.io/name: boresim-pg, app.kubernetes.io/component: api}
spec:
  replicas: 2
  selector:
    matchLabels: {app.kubernetes.io/name: boresim-pg, app.kubernetes.io/component: api}
  template:
    metadata:
      labels: {app.kubernetes.io/name: boresim-pg, app.kubernetes.io/component: api}
    spec:
      terminationGracePeriodSeconds: 45
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        seccompProfile: {type: RuntimeDefault}
      containers:
        - name: boresim
          image: boresim:latest
          args: ["serve"]
          ports:
            - {name: http, containerPort: 8080}
          env:
            - {name: BORESIM_ADDR, value: "0.0.0.0:8080"}
            - name: BORESIM_DATABASE_URL
              valueFrom:
                secretKeyRef: {name: boresim-database, key: url}
            - {name: BORESIM_WORKER_THREADS, value: "0"}   # API only; the workers compute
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
          livenessProbe:
            httpGet: {path: /healthz, port: http}
            periodSeconds: 10
          resources:
            requests: {cpu: "1", memory: 512Mi}
            limits: {cpu: "2", memory: 2Gi}
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities: {drop: ["ALL"]}
          volumeMounts:
            - {name: tmp, mountPath: /tmp}   # the root filesystem is read-only
      volumes:
        - name: tmp
          emptyDir: {sizeLimit: 1Gi}
---
apiVersion: apps/v1
kind: Deployment
metadata:
  name: boresim-worker
  labels: {app.kubernetes.io/name: boresim-pg, app.kubernetes.io/component: worker}
spec:
  replicas: 3
  selector:
    matchLabels: {app.kubernetes.io/name: boresim-pg, app.kubernetes.io/component: worker}
  template:
    metadata:
      labels: {app.kubernetes.io/name: boresim-pg, app.kubernetes.io/component: worker}
    spec:
      terminationGracePeriodSeconds: 45   # SIGTERM: finish or release the leases within the grace period
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        seccompProfile: {type: RuntimeDefault}
      containers:
        - name: worker
          image: boresim:latest
          args: ["worker"]
          env:
            - name: BORESIM_DATABASE_URL
              valueFrom:
                secretKeyRef: {name: boresim-database, key: url}
            - {name: BORESIM_WORKER_THREADS, value: "2"}
            - {name: BORESIM_LEASE_SECS, value: "30"}
            - {name: BORESIM_SHUTDOWN_GRACE_SECS, value: "30"}
            - {name: BORESIM_LOG_FORMAT, value: json}
          # no HTTP in a worker: liveness is the process itself; a hung worker stops heart-beating and its
          # leases expire, so its work is retried elsewhere
          resources:
            requests: {cpu: "2", memory: 1Gi}
            limits: {cpu: "2", memory: 4Gi}
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities: {drop: ["ALL"]}
          volumeMounts:
            - {name: tmp, mountPath: /tmp}   # the root filesystem is read-only
      volumes:
        - name: tmp
          emptyDir: {sizeLimit: 1Gi}
---
apiVersion: v1
kind: Service
metadata:
  name: boresim-api
  labels: {app.kubernetes.io/name: boresim-pg}
spec:
  selector: {app.kubernetes.io/name: boresim-pg, app.kubernetes.io/component: api}
  ports:
    - {name: http, port: 80, targetPort: http}
