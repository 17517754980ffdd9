# 5415M course keeping in irregular stern-quartering waves: the paper's best setup for
# NOW = 4 (NIW 8, NDE 2, NTS 2; Serani et al., sec. 5, 5415M contour plots).
# State: ship motions in the carriage frame projected on the ship axes, plus rudder angle.
forecaster:
  ros__parameters:
    # the recommended forecaster (backtested selection, calibrated 90 % band); 'paper'
    # runs the fixed ADMD setup below exactly as the paper
    method: 'auto'
    # 256 waves (70 min) bring auto to the linear limit (docs/decisions/skill-v3.md)
    history_waves: 256
    interval_level: 0.9
    variables: ['surge', 'sway', 'heave', 'roll', 'pitch', 'yaw', 'rudder']
    niw: 8
    nde: 2
    nts: 2
    now: 4
    samples_per_wave: 32
    # a grid row is the mean of each input over its grid step, so every message counts
    grid_sampling: 'mean'
    # mean encounter period 2 pi m0 / m1 at Fr 0.33, heading 300 deg (bags: 16.42 s)
    encounter_period: 16.42
    te_variable: 'pitch'
    refit_every: 1
    stabilize: true
    # odometry 20 Hz, rudder 10 Hz: four grid steps (dt = 0.513 s) of silence reset the grid
    max_gap_s: 2.0
    stale_timeout_s: 2.0
    input_qos: 'sensor_data'
    # room for the auto method's full backtest and modal table (about 0.5 s for KCS) at
    # 10x the nominal input rate (bench/bench_load.py)
    qos_depth: 1000
