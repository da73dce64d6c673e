# deploy/k8s/prometheus-adapter.yaml - the prometheus-adapter rule that serves mdcd's
# autoscaling signal to the HPA in deploy/k8s/hpa.yaml (docs/DEPLOY.md, "Autoscaling").
#
# This is the adapter's own config format (the file given to its --config flag). With the
# prometheus-community Helm chart, put the list under `rules.custom` in the chart's values.
# It assumes Prometheus scrapes each mdcd pod (the pod annotations in mdcd.yaml, or a
# PodMonitor) with `namespace` and `pod` labels, as the usual Kubernetes scrape configs add.
#
# mdcd_queue_wait_seconds_mean, per pod: the mean time from accepted to the first sampler
# step over the last minute, the same expression as the recording rule
# mdcd:queue_wait_seconds:mean_rate1m (deploy/prometheus/mdcd.rules.yml). A pod that started
# no request in that minute reports 0 (clamp_min on the denominator), so an idle pod counts as
# having room rather than having no value, which would hold the HPA back.
rules:
  - seriesQuery: 'mdcd_queue_wait_seconds_count{namespace!="",pod!=""}'
    resources:
      overrides:
        namespace: {resource: namespace}
        pod: {resource: pod}
    name:
      matches: "^mdcd_queue_wait_seconds_count$"
      as: "mdcd_queue_wait_seconds_mean"
    metricsQuery: >-
      sum by (<<.GroupBy>>) (rate(mdcd_queue_wait_seconds_sum{<<.LabelMatchers>>}[1m]))
      / clamp_min(sum by (<<.GroupBy>>) (rate(mdcd_queue_wait_seconds_count{<<.LabelMatchers>>}[1m])), 1e-9)
