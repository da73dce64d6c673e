# deploy/prometheus/mdcd.rules.test.yml - unit tests of mdcd.rules.yml:
#   promtool test rules deploy/prometheus/mdcd.rules.test.yml
# (tests/cli/prometheus.sh runs it.) Each alert has an instance that must fire and one that
# must not; the series are what a real mdcd exports (the names, labels and roles of
# docs/SERVER.md), scraped every minute.
rule_files: [mdcd.rules.yml]
evaluation_interval: 1m
tests:
  - name: queue saturation
    interval: 1m
    input_series:
      - {series: 'mdcd_queue_depth{job="mdcd",instance="a:8700"}', values: '250x20'}
      - {series: 'mdcd_queue_capacity{job="mdcd",instance="a:8700"}', values: '256x20'}
      - {series: 'mdcd_queue_depth{job="mdcd",instance="b:8700"}', values: '100x20'}
      - {series: 'mdcd_queue_capacity{job="mdcd",instance="b:8700"}', values: '256x20'}
    promql_expr_test:
      - expr: mdcd:queue_saturation:ratio{instance="b:8700"}
        eval_time: 5m
        exp_samples:
          - {labels: 'mdcd:queue_saturation:ratio{job="mdcd",instance="b:8700"}', value: 0.390625}
    alert_rule_test:
      - {alertname: MdcdQueueSaturated, eval_time: 3m, exp_alerts: []}   # pending, not firing
      - alertname: MdcdQueueSaturated
        eval_time: 10m
        exp_alerts:
          - exp_labels: {severity: warning, job: mdcd, instance: "a:8700"}
            exp_annotations:
              summary: "mdcd a:8700: queue 97.66% full"
              description: "More than 80% of queue_size has been waiting for a worker for 5 minutes; at 100% new requests get `busy`. Add instances (the autoscaler should already be doing so, on mdcd:queue_wait_seconds:mean_rate1m) or raise workers.\n"

  - name: busy rate
    interval: 1m
    input_series:
      - {series: 'mdcd_requests_total{job="mdcd",instance="a:8700",outcome="busy"}', values: '0+6x20'}
      - {series: 'mdcd_requests_total{job="mdcd",instance="a:8700",outcome="done"}', values: '0+54x20'}
      - {series: 'mdcd_requests_total{job="mdcd",instance="b:8700",outcome="busy"}', values: '0+1x20'}
      - {series: 'mdcd_requests_total{job="mdcd",instance="b:8700",outcome="done"}', values: '0+99x20'}
    promql_expr_test:
      - expr: mdcd:busy:ratio_rate5m
        eval_time: 10m
        exp_samples:
          - {labels: 'mdcd:busy:ratio_rate5m{job="mdcd",instance="a:8700"}', value: 0.1}
          - {labels: 'mdcd:busy:ratio_rate5m{job="mdcd",instance="b:8700"}', value: 0.01}
    alert_rule_test:
      - alertname: MdcdBusyRateHigh
        eval_time: 12m
        exp_alerts:
          - exp_labels: {severity: critical, job: mdcd, instance: "a:8700"}
            exp_annotations:
              summary: "mdcd a:8700: 10% of requests refused busy"
              description: "More than 5% of `complete` requests were answered `busy` over 5 minutes: the queue is full, clients exceed max_inflight, or the model is loading.\n"

  - name: queue wait mean (the autoscaling signal)
    interval: 1m
    input_series:
      # 10 requests a minute waiting 0.3 s each
      - {series: 'mdcd_queue_wait_seconds_sum{job="mdcd",instance="a:8700"}', values: '0+3x10'}
      - {series: 'mdcd_queue_wait_seconds_count{job="mdcd",instance="a:8700"}', values: '0+10x10'}
      # idle: no request started, so no mean (not 0/0)
      - {series: 'mdcd_queue_wait_seconds_sum{job="mdcd",instance="b:8700"}', values: '5x10'}
      - {series: 'mdcd_queue_wait_seconds_count{job="mdcd",instance="b:8700"}', values: '20x10'}
    promql_expr_test:
      # rounded to 1 ms: promtool 2.42 compares floats exactly
      - expr: round(mdcd:queue_wait_seconds:mean_rate1m, 0.001)
        eval_time: 5m
        exp_samples:
          - {labels: '{job="mdcd",instance="a:8700"}', value: 0.3}

  - name: time to first frame
    interval: 1m
    input_series:
      # a: every request between 1 and 2.5 s -> p95 2.425 s; b: all under 1 s -> p95 0.95 s
      - {series: 'mdcd_time_to_first_frame_seconds_bucket{job="mdcd",instance="a:8700",le="1"}', values: '0x30'}
      - {series: 'mdcd_time_to_first_frame_seconds_bucket{job="mdcd",instance="a:8700",le="2.5"}', values: '0+10x30'}
      - {series: 'mdcd_time_to_first_frame_seconds_bucket{job="mdcd",instance="a:8700",le="+Inf"}', values: '0+10x30'}
      - {series: 'mdcd_time_to_first_frame_seconds_bucket{job="mdcd",instance="b:8700",le="1"}', values: '0+10x30'}
      - {series: 'mdcd_time_to_first_frame_seconds_bucket{job="mdcd",instance="b:8700",le="2.5"}', values: '0+10x30'}
      - {series: 'mdcd_time_to_first_frame_seconds_bucket{job="mdcd",instance="b:8700",le="+Inf"}', values: '0+10x30'}
    promql_expr_test:
      - expr: round(mdcd:time_to_first_frame_seconds:p95_rate5m, 0.001)
        eval_time: 10m
        exp_samples:
          - {labels: '{job="mdcd",instance="a:8700"}', value: 2.425}
          - {labels: '{job="mdcd",instance="b:8700"}', value: 0.95}
    alert_rule_test:
      - {alertname: MdcdTimeToFirstFrameSlow, eval_time: 8m, exp_alerts: []}
      - alertname: MdcdTimeToFirstFrameSlow
        eval_time: 20m
        exp_alerts:
          - exp_labels: {severity: warning, job: mdcd, instance: "a:8700"}
            exp_annotations:
              summary: "mdcd a:8700: p95 time to first frame 2.425s"
              description: "The 95th percentile of the time from a request's arrival to its first frame has been above 2 s for 10 minutes (queue wait plus the sampler's steps).\n"

  - name: quality drift after a reload
    interval: 1m
    input_series:
      # a: generation 1 (previous) ended at 5% above p95 in seam_acc; generation 2 (current)
      # runs at 40%: a drift of 0.35 -> fires once 50 transitions are scored (10 min) + 10 min.
      - {series: 'mdcd_quality_generation{job="mdcd",instance="a:8700",generation="1",role="previous"}', values: '1x40'}
      - {series: 'mdcd_quality_generation{job="mdcd",instance="a:8700",generation="2",role="current"}', values: '1x40'}
      - {series: 'mdcd_transitions_scored_total{job="mdcd",instance="a:8700",generation="1"}', values: '200x40'}
      - {series: 'mdcd_transition_above_p95_total{job="mdcd",instance="a:8700",generation="1",figure="seam_acc"}', values: '10x40'}
      - {series: 'mdcd_transitions_scored_total{job="mdcd",instance="a:8700",generation="2"}', values: '0+5x40'}
      - {series: 'mdcd_transition_above_p95_total{job="mdcd",instance="a:8700",generation="2",figure="seam_acc"}', values: '0+2x40'}
      # b: the same reload, the new model at 6%: no drift
      - {series: 'mdcd_quality_generation{job="mdcd",instance="b:8700",generation="1",role="previous"}', values: '1x40'}
      - {series: 'mdcd_quality_generation{job="mdcd",instance="b:8700",generation="2",role="current"}', values: '1x40'}
      - {series: 'mdcd_transitions_scored_total{job="mdcd",instance="b:8700",generation="1"}', values: '200x40'}
      - {series: 'mdcd_transition_above_p95_total{job="mdcd",instance="b:8700",generation="1",figure="seam_acc"}', values: '10x40'}
      - {series: 'mdcd_transitions_scored_total{job="mdcd",instance="b:8700",generation="2"}', values: '0+5x40'}
      - {series: 'mdcd_transition_above_p95_total{job="mdcd",instance="b:8700",generation="2",figure="seam_acc"}', values: '0+0.3x40'}
      # c: a large drift, but only 1 transition a minute: too few scored (< 50) to judge
      - {series: 'mdcd_quality_generation{job="mdcd",instance="c:8700",generation="1",role="previous"}', values: '1x40'}
      - {series: 'mdcd_quality_generation{job="mdcd",instance="c:8700",generation="2",role="current"}', values: '1x40'}
      - {series: 'mdcd_transitions_scored_total{job="mdcd",instance="c:8700",generation="1"}', values: '200x40'}
      - {series: 'mdcd_transition_above_p95_total{job="mdcd",instance="c:8700",generation="1",figure="seam_acc"}', values: '10x40'}
      - {series: 'mdcd_transitions_scored_total{job="mdcd",instance="c:8700",generation="2"}', values: '0+1x40'}
      - {series: 'mdcd_transition_above_p95_total{job="mdcd",instance="c:8700",generation="2",figure="seam_acc"}', values: '0+1x40'}
      # d: no reload yet (only a current generation): nothing to compare with
      - {series: 'mdcd_quality_generation{job="mdcd",instance="d:8700",generation="1",role="current"}', values: '1x40'}
      - {series: 'mdcd_transitions_scored_total{job="mdcd",instance="d:8700",generation="1"}', values: '0+5x40'}
      - {series: 'mdcd_transition_above_p95_total{job="mdcd",instance="d:8700",generation="1",figure="seam_acc"}', values: '0+4x40'}
    promql_expr_test:
      - expr: mdcd:transition_above_p95:share_current{instance="a:8700"}
        eval_time: 20m
        exp_samples:
          - {labels: 'mdcd:transition_above_p95:share_current{job="mdcd",instance="a:8700",figure="seam_acc"}', value: 0.4}
      - expr: mdcd:transition_above_p95:share_previous{instance="a:8700"}
        eval_time: 20m
        exp_samples:
          - {labels: 'mdcd:transition_above_p95:share_previous{job="mdcd",instance="a:8700",figure="seam_acc"}', value: 0.05}
    alert_rule_test:
      - {alertname: MdcdQualityDriftAfterReload, eval_time: 15m, exp_alerts: []}
      - alertname: MdcdQualityDriftAfterReload
        eval_time: 25m
        exp_alerts:
          - exp_labels: {severity: warning, job: mdcd, instance: "a:8700", figure: seam_acc}
            exp_annotations:
              summary: "mdcd a:8700: seam_acc worse since the model reload"
              description: "Since the last successful reload (SIGHUP), the share of transitions whose seam_acc is above real motion's 95th percentile is 35% higher than with the previous model (at least 50 transitions scored). Compare the model files; SIGHUP with the old file reverts.\n"

  - name: model reload failed
    interval: 1m
    input_series:
      - {series: 'mdcd_model_reloads_failed_total{job="mdcd",instance="a:8700"}', values: '0x5 1x10'}
      - {series: 'mdcd_model_reloads_failed_total{job="mdcd",instance="b:8700"}', values: '0x15'}
    alert_rule_test:
      - {alertname: MdcdModelReloadFailed, eval_time: 4m, exp_alerts: []}
      - alertname: MdcdModelReloadFailed
        eval_time: 8m
        exp_alerts:
          - exp_labels: {severity: warning, job: mdcd, instance: "a:8700"}
            exp_annotations:
              summary: "mdcd a:8700: a model reload failed; the old model keeps serving"
              description: The log line msg="model reload failed; keeping the old model" says why.
