rosbag2_bagfile_information:
  compression_format: ''
  compression_mode: ''
  custom_data:
    case: kcs
    mean_encounter_period_s: '1.3197294330701037'
    noise: none
    seed: '2306'
    ship_dmd_forecast.metadata: '{"bag": "kcs_short", "case": "kcs", "child_frame_id":
      "base_link", "description": "KCS model turning circle, a short independent run
      (tests, demo)", "duration_s": 120.0, "format": "ship_dmd_forecast.bag/1", "frame_id":
      "earth", "interpolation": "record samples where stamps fall on them, else cubic
      spline (motions, propeller) and linear (rudder); yaw unwrapped first", "noise":
      null, "noise_seed": null, "precision": "float32", "quaternion": "REP 103 z-y-x
      Euler angles, yaw wrapped to (-pi, pi]", "record_step_s": 0.01, "run": {"case":
      "kcs", "dmd_step_s": 0.04124154478344074, "mean_encounter_period_s": 1.3197294330701037,
      "nominal_speed_m_s": 0.8078004873077269, "samples_per_wave": 32, "sea_state":
      {"sea_state": "regular", "wave_heading_deg": 180.0, "wave_height_m": 0.04499217527386542,
      "wave_length_m": 2.699530516431925, "wave_number_rad_m": 2.327510383355221,
      "wave_omega_rad_s": 4.7775600154190085, "wave_phase_rad": 5.958074286667011,
      "waves": true}, "seed": 2306, "simulator_version": "kcs-mmg-2ts-2.0"}, "simulation":
      {"breadth_m": 0.3779342723004695, "case": "kcs", "draught_m": 0.1267605633802817,
      "dt_s": 0.01, "encounter_frequency_max_rad_s": 6.575786969516691, "encounter_frequency_min_rad_s":
      3.831758741807428, "encounter_frequency_range_rad_s": [3.831758741807428, 6.575786969516691],
      "froude": 0.157, "guess_inputs": {"added_resistance_head": 3.0, "drift_force_beam":
      0.03, "drift_moment": 0.008, "gm_full_m": 0.6, "heave_damping_ratio": 0.3, "kg_full_m":
      12.96, "kxx_over_b": 0.4, "pitch_damping_ratio": 0.35, "roll_damping_ratio":
      0.06}, "initial_heading_offset_rad": -0.005244238658199018, "initial_speed_offset_m_s":
      0.003855282736773308, "lpp_m": 2.699530516431925, "mean_encounter_period_s":
      1.3197294330701037, "model": "MMG 3-DOF (Yasukawa & Yoshimura 2015) + 1-DOF
      roll, KCS coefficients of Yoshimura, Ueno & Tsukada (2008); two-time-scale wave
      effects (Yasukawa 2023; Zhang, Zou & Deng 2017); first-order Froude-Krylov surge
      force", "model_scale": 85.2, "nominal_speed_m_s": 0.8078004873077269, "propeller_rps":
      10.710609188202486, "reference_point": "midship, still waterline", "rudder_deg_starboard":
      35.0, "rudder_execute_s": 10.0, "sea_state": "regular", "seed": 2306, "simulator_version":
      "kcs-mmg-2ts-2.0", "wave_heading_deg": 180.0, "wave_height_m": 0.04499217527386542,
      "wave_length_m": 2.699530516431925, "wave_number_rad_m": 2.327510383355221,
      "wave_omega_rad_s": 4.7775600154190085, "wave_phase_rad": 5.958074286667011,
      "waves": true, "yaw_continuous": true}, "stamp_epoch_ns": 0, "stamps": "header
      stamp = bag receive time = simulated time [ns] + stamp_epoch_ns", "topics":
      {"odometry": {"fields": ["x", "y", "z", "qx", "qy", "qz", "qw", "u", "v", "w",
      "p", "q", "r"], "message_count": 12001, "offset_s": 0.0, "rate_hz": 100.0, "topic":
      "/ship/odometry", "type": "nav_msgs/msg/Odometry"}, "propeller": {"fields":
      ["thrust", "torque"], "message_count": 6000, "offset_s": 0.007, "rate_hz": 50.0,
      "topic": "/ship/propeller", "type": "geometry_msgs/msg/WrenchStamped"}, "rudder":
      {"fields": ["rudder"], "message_count": 4800, "offset_s": 0.013, "rate_hz":
      40.0, "topic": "/ship/rudder", "type": "sensor_msgs/msg/JointState"}}}'
    simulator_version: kcs-mmg-2ts-2.0
  duration:
    nanoseconds: 120000000000
  files:
  - duration:
      nanoseconds: 120000000000
    message_count: 22801
    path: kcs_short.mcap
    starting_time:
      nanoseconds_since_epoch: 0
  message_count: 22801
  relative_file_paths:
  - kcs_short.mcap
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
  - message_count: 4800
    topic_metadata:
      name: /ship/rudder
      offered_qos_profiles: []
      serialization_format: cdr
      type: sensor_msgs/msg/JointState
      type_description_hash: 
        RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e
  - message_count: 6000
    topic_metadata:
      name: /ship/propeller
      offered_qos_profiles: []
      serialization_format: cdr
      type: geometry_msgs/msg/WrenchStamped
      type_description_hash: 
        RIHS01_8dc3deaf06b2ab281f9f9a742a8961c328ca7cec16e3fd6586d3a5c83fa78f77
  version: 9
