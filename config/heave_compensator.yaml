# Heave compensator for 5415M (full scale, with config/5415m.yaml's forecaster): a gangway
# or crane tip aft and to port, the deck point and limits of bench/bench_control.py, so that
# the node runs what the bench measures. Limits from the point's motion in
# bags/5415m_course_keeping (clean): stroke 1 sd of the motion (it binds), velocity and
# acceleration 1.5 sd of their own (sd 2.53 m, 0.94 m/s, 0.36 m/s^2).
heave_compensator:
  ros__parameters:
    rate_hz: 10.0
    horizon_s: 32.0
    # x = -0.4 Lpp aft of the reference point, y = 0.3 B to port (Lpp 142 m, B 19.06 m)
    point_x_m: -56.8
    point_y_m: 5.718
    stroke_m: 2.53
    max_velocity_m_s: 1.41
    max_acceleration_m_s2: 0.53
    latency_s: 0.0
    actuator_lag_s: 0.0
    # without a forecast: the measured velocity extrapolated, decaying over 1 s (the
    # stronger reactive baseline; docs/control.md)
    no_preview: 'extrapolate'
    extrapolation_s: 1.0
    # two encounter waves (T_e 16.42 s): one missed forecast is bridged, two are not; the
    # node also needs the forecast to reach the end of the horizon (NOW 4 = 65.7 s ahead)
    max_forecast_age_s: 33.0
    use_band: true
    odometry_topic: '/ship/odometry'
    forecast_topic: '/forecaster/forecast/trajectory'
    lower_topic: '/forecaster/forecast/lower'
    upper_topic: '/forecaster/forecast/upper'
    input_qos: 'sensor_data'
    qos_depth: 10
