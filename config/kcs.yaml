# KCS turning circle in regular waves: the paper's best setup for NOW = 4
# (NIW 8, NDE 4, NTS 2; Serani et al., sec. 5, KCS contour plots. The conclusions
# paragraph quotes NDE 2 / NTS 4 instead; the results section and figure are used here).
# State: earth-frame position, body velocities, pitch, roll, drift angle, thrust, torque.
forecaster:
  ros__parameters:
    # the recommended forecaster (backtested selection, calibrated 90 % band); 'paper'
    # runs the fixed ADMD setup below exactly as the paper
    method: 'auto'
    # 64 waves: the KCS turn is not stationary, and the 10 % CPU budget (docs/benchmarks.md)
    history_waves: 64
    interval_level: 0.9
    variables: ['x', 'y', 'z', 'u', 'v', 'w', 'pitch', 'roll', 'drift_angle', 'thrust', 'torque']
    niw: 8
    nde: 4
    nts: 2
    now: 4
    samples_per_wave: 32
    # a grid row is the mean of each input over its grid step, so every message counts
    grid_sampling: 'mean'
    # mean encounter period over the turn; it varies from about 0.95 s to 1.65 s with
    # heading. 0 would track it online from the pitch up-crossings (see the README).
    encounter_period: 1.32
    te_variable: 'pitch'
    refit_every: 1
    # forecasts only at refits here (the 10 % CPU budget, docs/benchmarks.md); a controller
    # that wants a preview from the last observation sets e.g. 8 (every 0.33 s)
    reissue_rows: 0
    stabilize: true
    # odometry 100 Hz, propeller 50 Hz: five grid steps (dt = 0.041 s) of silence reset
    max_gap_s: 0.2
    stale_timeout_s: 2.0
    input_qos: 'sensor_data'
    # room for the auto method's full backtest and modal table (about 0.5 s for KCS) at
    # 10x the nominal input rate (bench/bench_load.py)
    qos_depth: 1000
