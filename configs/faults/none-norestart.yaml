# No fault; the bank without its restart (estimator.restart_median_nis: 0, the default until
# the 600-trial study in docs/results.md, "Deviations from the paper"). By default the bank restarts itself on the
# current range circle when the median NIS of its last 200 fused ranges is above 3 (a
# consistent filter's is 0.45), or after 400 ranges in a row rejected by the gate (off
# here: no gate).
estimator:
  restart_median_nis: 0.0
