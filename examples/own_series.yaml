# Parameters of the forecaster for examples/own_series.csv (see README, "Evaluate your own
# series in two commands"). Only the keys the study reads are set; the node takes its defaults
# for the rest.
forecaster:
  ros__parameters:
    variables: ['heave', 'roll', 'pitch', 'yaw', 'rudder']
    samples_per_wave: 32
    encounter_period: 5.0
    te_variable: 'pitch'
    stabilize: true
    max_gap_s: 1.0
    niw: 2
    nde: 1
    nts: 2
    now: 1
