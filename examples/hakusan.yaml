# HAKUSAN, a full-scale ship crossing the Pacific (Kitagawa's navigation record; 1000 rows at
# 1 Hz, no time column): yaw rate, roll, pitch and rudder angle, in deg/s and deg. The data
# are not shipped; docs/real-record.md says where to get them and how to run the study.
# State: roll, pitch, yaw rate r and rudder angle (rudder is a state variable, as in 5415M).
forecaster:
  ros__parameters:
    method: 'auto'
    history_waves: 64
    interval_level: 0.9
    variables: ['roll', 'pitch', 'r', 'rudder']
    # the paper's best setup for NOW = 4 (5415M)
    niw: 8
    nde: 2
    nts: 2
    now: 4
    samples_per_wave: 32
    grid_sampling: 'mean'
    # mean zero up-crossing period of the pitch record: 100 intervals over 986.1 s (the
    # median up-crossing interval, which encounter_period 0 would estimate, is 9.24 s)
    encounter_period: 9.86
    te_variable: 'pitch'
    refit_every: 1
    stabilize: true
    # a message every 1 s, i.e. every 3.2 grid steps (dt = 0.308 s)
    max_gap_s: 3.0
    stale_timeout_s: 2.0
    input_qos: 'sensor_data'
    qos_depth: 1000
