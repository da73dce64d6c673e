# deploy/k8s/hpa.yaml - autoscaling for deploy/k8s/mdcd.yaml (docs/DEPLOY.md, "Autoscaling").
#
#   kubectl apply -f deploy/k8s/mdcd.yaml -f deploy/k8s/hpa.yaml
#   kubectl get hpa mdcd -w
#   kubectl get --raw "/apis/custom.metrics.k8s.io/v1beta1/namespaces/default/pods/*/mdcd_queue_wait_seconds_mean"
#
# The signal is each pod's mean queue wait over the last minute (accepted -> first sampler
# step, mdcd_queue_wait_seconds), served to the HPA as a Pods metric by prometheus-adapter
# with the rule in deploy/k8s/prometheus-adapter.yaml. Why queue wait and not the busy rate:
# a request waits in the queue only when every row of the running batch (max_batch) is taken,
# so the wait grows with load before any client is refused, and it falls to about one step
# time when a pod has room. `busy` comes later (the queue is already full) and also counts
# clients over their own in-flight limit and requests during a model load, which more pods
# would not fix. The busy rate is an alert (deploy/prometheus/mdcd.rules.yml), not a signal.
#
# Scale-in loses nothing when the pod being removed finishes its accepted requests: the
# Deployment's preStop pause (endpoint removal reaches the proxies), then SIGTERM's drain
# (drain_timeout), all inside terminationGracePeriodSeconds (tests/cli/k8s_hpa.sh checks the
# sums). scaleDown removes one pod per 2 minutes, longer than a pod's whole termination, so
# at most one pod drains at a time, after 10 minutes of lower load.
#
# Tested only by schema and cross-checks against mdcd.yaml (tests/cli/k8s_hpa.sh), not on a
# cluster; the drain and retry behaviour itself is tested for real behind nginx
# (tests/cli/scale_in.sh). See docs/DEPLOY.md.
apiVersion: autoscaling/v2
kind: HorizontalPodAutoscaler
metadata:
  name: mdcd
  labels: {app: mdcd}
spec:
  scaleTargetRef:
    apiVersion: apps/v1
    kind: Deployment
    name: mdcd
  minReplicas: 2
  maxReplicas: 10
  metrics:
    - type: Pods
      pods:
        metric:
          name: mdcd_queue_wait_seconds_mean
        target:
          # 200 ms of mean queue wait per pod: several sampler steps of the bundled model, a
          # fraction of a 100-step request. Lower it for a tighter time to first frame.
          type: AverageValue
          averageValue: 200m
  behavior:
    scaleUp:
      stabilizationWindowSeconds: 0
      selectPolicy: Max
      policies:
        - {type: Pods, value: 2, periodSeconds: 60}
        - {type: Percent, value: 100, periodSeconds: 60}
    scaleDown:
      stabilizationWindowSeconds: 600
      selectPolicy: Min
      policies:
        - {type: Pods, value: 1, periodSeconds: 120}
---
# Voluntary disruptions (node drains) take one pod at a time too, each with the same
# preStop + drain.
apiVersion: policy/v1
kind: PodDisruptionBudget
metadata:
  name: mdcd
  labels: {app: mdcd}
spec:
  maxUnavailable: 1
  selector:
    matchLabels: {app: mdcd}
