# deploy/prometheus/mdcd.rules.yml - recording and alerting rules for mdcd (docs/SERVER.md,
# "Metrics" and "Quality"; docs/DEPLOY.md, "Prometheus rules").
#
#   promtool check rules deploy/prometheus/mdcd.rules.yml
#   promtool test rules deploy/prometheus/mdcd.rules.test.yml     # the unit tests beside it
#
# Load it with `rule_files: [/etc/prometheus/mdcd.rules.yml]`. Every rule keeps the target's
# `job` and `instance` labels (and whatever else the scrape config adds, e.g. namespace and
# pod on Kubernetes), so each mdcd instance is judged on its own: the queue, the model
# generation and the quality counters are per process.
#
# Thresholds are starting points for the bundled model on 2 cores; each says what it guards.
groups:
  - name: mdcd.recording
    rules:
      # Share of the queue in use: 1 means new requests get `busy`.
      - record: mdcd:queue_saturation:ratio
        expr: mdcd_queue_depth / mdcd_queue_capacity
      # Share of `complete` requests refused `busy` (queue full, per-connection in-flight
      # limit, model still loading) over 5 minutes.
      - record: mdcd:busy:ratio_rate5m
        expr: >
          sum without (outcome) (rate(mdcd_requests_total{outcome="busy"}[5m]))
          / (sum without (outcome) (rate(mdcd_requests_total[5m])) > 0)
      # Mean queue wait (accepted -> first sampler step) over 1 minute: the autoscaling
      # signal (deploy/k8s/hpa.yaml scales on the same expression through prometheus-adapter).
      - record: mdcd:queue_wait_seconds:mean_rate1m
        expr: >
          rate(mdcd_queue_wait_seconds_sum[1m])
          / (rate(mdcd_queue_wait_seconds_count[1m]) > 0)
      - record: mdcd:time_to_first_frame_seconds:p95_rate5m
        expr: histogram_quantile(0.95, rate(mdcd_time_to_first_frame_seconds_bucket[5m]))
      # Per generation and figure: the share of that generation's scored transitions above
      # real motion's 95th percentile (over the generation's life in this process).
      - record: mdcd:transition_above_p95:share
        expr: >
          mdcd_transition_above_p95_total
          / on (job, instance, generation) group_left ()
          (mdcd_transitions_scored_total > 0)
      # The same for the current and the previous generation, without the generation label,
      # so the two can be subtracted (mdcd_quality_generation names the roles).
      - record: mdcd:transition_above_p95:share_current
        expr: >
          max without (generation) (mdcd:transition_above_p95:share
            * on (job, instance, generation) group_left () mdcd_quality_generation{role="current"})
      - record: mdcd:transition_above_p95:share_previous
        expr: >
          max without (generation) (mdcd:transition_above_p95:share
            * on (job, instance, generation) group_left () mdcd_quality_generation{role="previous"})
      - record: mdcd:transitions_scored:current
        expr: >
          max without (generation) (mdcd_transitions_scored_total
            * on (job, instance, generation) group_left () mdcd_quality_generation{role="current"})

  - name: mdcd.alerts
    rules:
      - alert: MdcdQueueSaturated
        expr: mdcd:queue_saturation:ratio > 0.8
        for: 5m
        labels: {severity: warning}
        annotations:
          summary: "mdcd {{ $labels.instance }}: queue {{ $value | humanizePercentage }} full"
          description: >
            More than 80% of queue_size has been waiting for a worker for 5 minutes; at 100%
            new requests get `busy`. Add instances (the autoscaler should already be doing so,
            on mdcd:queue_wait_seconds:mean_rate1m) or raise workers.
      - alert: MdcdBusyRateHigh
        expr: mdcd:busy:ratio_rate5m > 0.05
        for: 5m
        labels: {severity: critical}
        annotations:
          summary: "mdcd {{ $labels.instance }}: {{ $value | humanizePercentage }} of requests refused busy"
          description: >
            More than 5% of `complete` requests were answered `busy` over 5 minutes: the queue
            is full, clients exceed max_inflight, or the model is loading.
      - alert: MdcdTimeToFirstFrameSlow
        expr: mdcd:time_to_first_frame_seconds:p95_rate5m > 2
        for: 10m
        labels: {severity: warning}
        annotations:
          summary: "mdcd {{ $labels.instance }}: p95 time to first frame {{ $value | humanizeDuration }}"
          description: >
            The 95th percentile of the time from a request's arrival to its first frame has
            been above 2 s for 10 minutes (queue wait plus the sampler's steps).
      - alert: MdcdQualityDriftAfterReload
        expr: >
          (mdcd:transition_above_p95:share_current - mdcd:transition_above_p95:share_previous) > 0.10
          and on (job, instance) (mdcd:transitions_scored:current >= 50)
        for: 10m
        labels: {severity: warning}
        annotations:
          summary: "mdcd {{ $labels.instance }}: {{ $labels.figure }} worse since the model reload"
          description: >
            Since the last successful reload (SIGHUP), the share of transitions whose
            {{ $labels.figure }} is above real motion's 95th percentile is {{ $value | humanizePercentage }}
            higher than with the previous model (at least 50 transitions scored). Compare the
            model files; SIGHUP with the old file reverts.
      - alert: MdcdModelReloadFailed
        expr: increase(mdcd_model_reloads_failed_total[15m]) > 0
        labels: {severity: warning}
        annotations:
          summary: "mdcd {{ $labels.instance }}: a model reload failed; the old model keeps serving"
          description: The log line msg="model reload failed; keeping the old model" says why.
