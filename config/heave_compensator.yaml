# Heave compensator for 5415M (full scale, config/5415m.yaml's forecaster): a gangway or
# crane tip aft and to starboard. Limits sized to the point's motion in bags/5415m_short
# (standard deviation 1.13 m, 0.48 m/s, 0.22 m/s^2), so that the stroke binds (1 sd).
heave_compensator:
  ros__parameters:
    rate_hz: 10.0
    horizon_s: 32.0
    # 50 m aft of the reference point, 8 m to starboard (REP 103: y to port)
    point_x_m: -50.0
    point_y_m: -8.0
    stroke_m: 1.1
    max_velocity_m_s: 1.5
    max_acceleration_m_s2: 1.0
    latency_s: 0.0
    actuator_lag_s: 0.0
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
