# Range dropouts, moderate: 20 % of ranges lost independently, plus 0.5-s bursts
# starting at 0.1/s (about 5 % of the time).
faults:
  dropout_probability: 0.2
  dropout_burst_rate: 0.1
  dropout_burst_duration: 0.5
