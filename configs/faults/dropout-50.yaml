# Range dropouts, severe: 50 % of ranges lost independently, plus 2-s bursts
# starting at 0.1/s (about 17 % of the time).
faults:
  dropout_probability: 0.5
  dropout_burst_rate: 0.1
  dropout_burst_duration: 2.0
