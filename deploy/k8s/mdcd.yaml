# deploy/k8s/mdcd.yaml - mdcd on Kubernetes: ConfigMap, Deployment, Service (docs/DEPLOY.md).
#
#   kubectl apply -f deploy/k8s/mdcd.yaml
#   kubectl rollout status deploy/mdcd
#   kubectl port-forward svc/mdcd 8700:8700      # then: mdc-load --server 127.0.0.1:8700
#
# The image is yours to build: the .deb (cmake/Packaging.cmake) installed on debian:bookworm-slim
# is enough (it pulls libwebsockets-evlib-uv). Probes use the HTTP endpoints on the WebSocket
# port: /healthz (the loop runs) for liveness, /readyz (model loaded, not draining) for
# readiness, so a pod leaves the Service endpoints as soon as SIGTERM starts its drain.
#
# The replica count is the HorizontalPodAutoscaler's (deploy/k8s/hpa.yaml: 2 to 10 pods on the
# mean queue wait), so the Deployment sets none: a `replicas:` here would reset the HPA's count
# on every apply. Without the HPA, add `replicas: 2` under spec.
#
# Scale-in and rolling updates lose no accepted request: the terminating pod leaves the
# endpoints, preStop waits 5 s for that to reach every proxy, then SIGTERM drains (new
# requests on connections still open to it get `shutting_down`, which clients retry on a new
# connection; accepted ones finish within drain_timeout), all inside
# terminationGracePeriodSeconds >= preStop + drain_timeout + 5 s.
apiVersion: v1
kind: ConfigMap
metadata:
  name: mdcd-config
  labels: {app: mdcd}
data:
  mdcd.conf: |
    # Same keys as deploy/mdcd.conf; listen on all addresses inside the pod.
    listen = "0.0.0.0"
    port = 8700
    model = "/usr/share/mdcd/models/default.safetensors"
    workers = 1
    threads = 0                 # cores / workers; the CPU limit below is what mdcd sees
    max_batch = 32
    queue_size = 256
    drain_timeout = 20          # < terminationGracePeriodSeconds - preStop sleep - 5
    log_level = "info"
---
apiVersion: apps/v1
kind: Deployment
metadata:
  name: mdcd
  labels: {app: mdcd}
spec:
  # replicas: set by deploy/k8s/hpa.yaml
  selector:
    matchLabels: {app: mdcd}
  strategy:
    type: RollingUpdate
    rollingUpdate: {maxUnavailable: 0, maxSurge: 1}
  template:
    metadata:
      labels: {app: mdcd}
      annotations:
        prometheus.io/scrape: "true"
        prometheus.io/port: "8700"
        prometheus.io/path: /metrics
    spec:
      terminationGracePeriodSeconds: 35
      securityContext:
        runAsNonRoot: true
        runAsUser: 65532
        runAsGroup: 65532
        seccompProfile: {type: RuntimeDefault}
      containers:
        - name: mdcd
          image: registry.example.com/mdcd:0.1.0
          args: ["--config", "/etc/mdcd/mdcd.conf"]
          ports:
            - {name: ws, containerPort: 8700, protocol: TCP}
          env:
            - {name: OPENBLAS_NUM_THREADS, value: "2"}
          resources:
            # mdcd sizes workers x BLAS threads from the CPUs it may use (sched_getaffinity);
            # with a CPU limit but no cpuset, set `threads` in the config to the limit.
            requests: {cpu: "2", memory: 512Mi}
            limits: {cpu: "2", memory: 1Gi}
          startupProbe:       # loading a large model may take a while
            httpGet: {path: /readyz, port: ws}
            periodSeconds: 2
            failureThreshold: 60
          readinessProbe:     # 503 while loading or draining: out of the Service at once
            httpGet: {path: /readyz, port: ws}
            periodSeconds: 2
            failureThreshold: 1
          livenessProbe:      # the event loop answers; a wedged loop is restarted
            httpGet: {path: /healthz, port: ws}
            periodSeconds: 10
            timeoutSeconds: 2
            failureThreshold: 3
          lifecycle:
            # Let endpoint controllers and proxies drop the pod before SIGTERM starts the
            # drain (new `complete`s would otherwise get `shutting_down` for a moment).
            preStop:
              exec: {command: ["/bin/sleep", "5"]}
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities: {drop: ["ALL"]}
          volumeMounts:
            - {name: config, mountPath: /etc/mdcd, readOnly: true}
            - {name: tmp, mountPath: /tmp}
      volumes:
        - name: config
          configMap: {name: mdcd-config}
        - name: tmp
          emptyDir: {medium: Memory, sizeLimit: 16Mi}
---
apiVersion: v1
kind: Service
metadata:
  name: mdcd
  labels: {app: mdcd}
spec:
  selector: {app: mdcd}
  ports:
    - {name: ws, port: 8700, targetPort: ws, protocol: TCP}
  # WebSocket connections are long-lived and kube-proxy balances per connection: enough for
  # mdc.v1 (one connection carries many requests). For least-connections balancing put an
  # ingress controller (ingress-nginx: the same settings as deploy/nginx/mdcd.conf) in front.
  sessionAffinity: None
