rosbag2_bagfile_information:
  compression_format: ''
  compression_mode: ''
  custom_data:
    case: 5415m
    mean_encounter_period_s: '16.418155608358717'
    noise: none
    seed: '1541'
    ship_dmd_forecast.metadata: '{"bag": "5415m_short", "case": "5415m", "child_frame_id":
      "base_link", "description": "5415M course keeping, an independent short run
      (tests, demo)", "duration_s": 600.0, "format": "ship_dmd_forecast.bag/1", "frame_id":
      "carriage", "interpolation": "record samples where stamps fall on them, else
      cubic spline (motions, propeller) and linear (rudder); yaw unwrapped first",
      "noise": null, "noise_seed": null, "precision": "float32", "quaternion": "REP
      103 z-y-x Euler angles, yaw wrapped to (-pi, pi]", "record_step_s": 0.05, "run":
      {"case": "5415m", "dmd_step_s": 0.5130673627612099, "mean_encounter_period_s":
      16.418155608358717, "nominal_speed_m_s": 12.31454726207992, "samples_per_wave":
      32, "sea_state": {"gamma": 3.3, "heading_deg": 300.0, "hs_m": 7.0, "n_wave_components":
      320, "tp_s": 9.2}, "seed": 1541, "simulator_version": "1.0"}, "simulation":
      {"autopilot_kd_s": 3.0, "autopilot_kp": 2.0, "bm_m": 4.375804337544775, "carriage_origin_m":
      [-28.210553799618918, 7.746917073572639], "carriage_velocity_m_s": [12.32122067885349,
      -0.20909640478591907], "case": "5415m", "dt_s": 0.05, "duration_s": 600.0, "final_surge_sway_m":
      [2.3242864978010402, -12.779309172771178], "finite": true, "froude": 0.33, "gamma":
      3.3, "gm_m": 1.95, "heading_deg": 300.0, "hs_m": 7.0, "kg_m": 7.55, "lpp_m":
      142.0, "max_abs_roll_deg": 29.856911537242446, "max_abs_rudder_deg": 26.103109651089976,
      "max_abs_yaw_deg": 10.02738718168209, "mean_encounter_period_s": 16.418155608358717,
      "mean_speed_m_s": 12.262026132213988, "model": "strip FK heave/pitch, nonlinear
      1-DOF roll (Ikeda damping), Clarke 1983 linear manoeuvring, PD autopilot", "n_wave_components":
      320, "nominal_speed_m_s": 12.31454726207992, "particulars_source": "SIMMAN 2014
      5415M", "roll_damping_B1_N_m_s": 37851366.100018136, "roll_damping_B2_N_m_s2":
      179921494.9241876, "roll_equivalent_damping_ratio_at_15deg": 0.09366062789226529,
      "roll_exceeds_45_deg": false, "roll_natural_frequency_rad_s": 0.5660599127297621,
      "rudder_limit_deg": 35.0, "rudder_rate_limit_deg_s": 9.0, "seed": 1541, "simulator_version":
      "1.0", "tp_s": 9.2, "wave_heading_convention": "direction of travel, CCW from
      course, 0 = following", "wave_hs_components_m": 7.0, "yaw_std_deg": 3.812589581132413},
      "stamp_epoch_ns": 0, "stamps": "header stamp = bag receive time = simulated
      time [ns] + stamp_epoch_ns", "topics": {"odometry": {"fields": ["x", "y", "z",
      "qx", "qy", "qz", "qw", "u", "v", "w", "p", "q", "r"], "message_count": 12001,
      "offset_s": 0.0, "rate_hz": 20.0, "topic": "/ship/odometry", "type": "nav_msgs/msg/Odometry"},
      "rudder": {"fields": ["rudder"], "message_count": 6000, "offset_s": 0.013, "rate_hz":
      10.0, "topic": "/ship/rudder", "type": "sensor_msgs/msg/JointState"}}}'
    simulator_version: '1.0'
  duration:
    nanoseconds: 600000000000
  files:
  - duration:
      nanoseconds: 600000000000
    message_count: 18001
    path: 5415m_short.mcap
    starting_time:
      nanoseconds_since_epoch: 0
  message_count: 18001
  relative_file_paths:
  - 5415m_short.mcap
  ros_distro: rosbags
  starting_time:
    nanoseconds_since_epoch: 0
  storage_identifier: mcap
  topics_with_message_count:
  - message_count: 12001
    topic_metadata:
      name: /ship/odometry
      offered_qos_profiles: []
      serialization_format: cdr
      type: nav_msgs/msg/Odometry
      type_description_hash: 
        RIHS01_3cc97dc7fb7502f8714462c526d369e35b603cfc34d946e3f2eda2766dfec6e0
  - message_count: 6000
    topic_metadata:
      name: /ship/rudder
      offered_qos_profiles: []
      serialization_format: cdr
      type: sensor_msgs/msg/JointState
      type_description_hash: 
        RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e
  version: 9
