rosbag2_bagfile_information:
  compression_format: ''
  compression_mode: ''
  custom_data:
    case: 5415m
    mean_encounter_period_s: '16.41724556128881'
    noise: white Gaussian, independent per channel and sample
    seed: '5415'
    ship_dmd_forecast.metadata: '{"bag": "5415m_course_keeping_noisy", "case": "5415m",
      "child_frame_id": "base_link", "description": "the same run as 5415m_course_keeping
      with marine sensor noise", "duration_s": 7000.0, "format": "ship_dmd_forecast.bag/1",
      "frame_id": "carriage", "interpolation": "record samples where stamps fall on
      them, else cubic spline (motions, propeller) and linear (rudder); yaw unwrapped
      first", "noise": {"model": "white Gaussian, independent per channel and sample",
      "std": {"p": 0.00034906585039886593, "pitch": 0.0008726646259971648, "q": 0.00034906585039886593,
      "r": 0.00034906585039886593, "roll": 0.0008726646259971648, "rudder": 0.0017453292519943296,
      "u": 0.02, "v": 0.02, "w": 0.02, "x": 0.02, "y": 0.02, "yaw": 0.0017453292519943296,
      "z": 0.05}, "units": "m, rad, m/s, rad/s, rad; thrust N, torque N m"}, "noise_seed":
      20261, "precision": "float32", "quaternion": "REP 103 z-y-x Euler angles, yaw
      wrapped to (-pi, pi]", "record_step_s": 0.05, "run": {"case": "5415m", "dmd_step_s":
      0.5130389237902753, "mean_encounter_period_s": 16.41724556128881, "nominal_speed_m_s":
      12.31454726207992, "samples_per_wave": 32, "sea_state": {"gamma": 3.3, "heading_deg":
      300.0, "hs_m": 7.0, "n_wave_components": 320, "tp_s": 9.2}, "seed": 5415, "simulator_version":
      "2.0"}, "simulation": {"autopilot_kd_s": 3.0, "autopilot_kp": 2.0, "bm_m": 5.764870277413694,
      "carriage_origin_m": [-32.02493592832748, -102.3010416880435], "carriage_velocity_m_s":
      [12.399137116109065, -0.14349654202525902], "case": "5415m", "crests": "long",
      "cwp": 0.7598849752013234, "displacement_m3": 8437.930948390473, "dt_s": 0.05,
      "duration_s": 7000.0, "final_surge_sway_m": [2.4547706919984194, 54.06170795853518],
      "finite": true, "froude": 0.33, "gamma": 3.3, "gm_m": 1.9500000000001219, "heading_deg":
      300.0, "hs_m": 7.0, "hydrodynamics": "zero-speed linear BEM table (capytaine
      3.0.0, 1584 hull + 636 lid panels); excitation at w, radiation at |w_e|", "kb_m":
      3.7343297225864287, "kg_m": 7.549200000000001, "km_m": 9.499200000000123, "kxx_m":
      7.052199999999999, "linear_only": false, "linear_prediction_std": {"heave_m":
      0.8835849934051156, "pitch_deg": 1.297986528122481, "roll_b_linear_N_m_s": 58459181.185929894,
      "roll_deg": 10.792141893489122, "roll_rate_deg_s": 4.179580434050949}, "lpp_m":
      142.0, "max_abs_roll_deg": 28.32935856432671, "max_abs_rudder_deg": 35.0, "max_abs_yaw_deg":
      15.246838634144156, "mean_encounter_period_s": 16.41724556128881, "mean_speed_m_s":
      12.38013407699793, "model": "BEM heave/pitch (frequency domain), coupled sway-roll-yaw
      with nonlinear roll (GZ, Ikeda damping), Clarke 1983 manoeuvring damping, PD
      autopilot", "n_wave_components": 320, "nominal_speed_m_s": 12.31454726207992,
      "particulars_source": "SIMMAN 2014 5415M; KG of DTMB 5512 (Tokyo 2015)", "roll_added_inertia_ratio":
      0.12990151126870292, "roll_damping_B1_N_m_s": 40130745.6636483, "roll_damping_B2_N_m_s2":
      179901048.96309242, "roll_equivalent_damping_ratio_at_15deg": 0.10038389148092841,
      "roll_exceeds_45_deg": false, "roll_natural_frequency_rad_s": 0.5833547363717967,
      "rudder_limit_deg": 35.0, "rudder_rate_limit_deg_s": 9.0, "seed": 5415, "simulator_version":
      "2.0", "spreading_s": null, "tp_s": 9.2, "wave_heading_convention": "direction
      of travel, CCW from course, 0 = following", "wave_hs_components_m": 6.999999999999999,
      "yaw_std_deg": 3.045652724878954}, "stamp_epoch_ns": 0, "stamps": "header stamp
      = bag receive time = simulated time [ns] + stamp_epoch_ns", "topics": {"odometry":
      {"fields": ["x", "y", "z", "qx", "qy", "qz", "qw", "u", "v", "w", "p", "q",
      "r"], "message_count": 140001, "offset_s": 0.0, "rate_hz": 20.0, "topic": "/ship/odometry",
      "type": "nav_msgs/msg/Odometry"}, "rudder": {"fields": ["rudder"], "message_count":
      70000, "offset_s": 0.013, "rate_hz": 10.0, "topic": "/ship/rudder", "type":
      "sensor_msgs/msg/JointState"}}}'
    simulator_version: '2.0'
  duration:
    nanoseconds: 7000000000000
  files:
  - duration:
      nanoseconds: 7000000000000
    message_count: 210001
    path: 5415m_course_keeping_noisy.mcap
    starting_time:
      nanoseconds_since_epoch: 0
  message_count: 210001
  relative_file_paths:
  - 5415m_course_keeping_noisy.mcap
  ros_distro: rosbags
  starting_time:
    nanoseconds_since_epoch: 0
  storage_identifier: mcap
  topics_with_message_count:
  - message_count: 140001
    topic_metadata:
      name: /ship/odometry
      offered_qos_profiles: []
      serialization_format: cdr
      type: nav_msgs/msg/Odometry
      type_description_hash: 
        RIHS01_3cc97dc7fb7502f8714462c526d369e35b603cfc34d946e3f2eda2766dfec6e0
  - message_count: 70000
    topic_metadata:
      name: /ship/rudder
      offered_qos_profiles: []
      serialization_format: cdr
      type: sensor_msgs/msg/JointState
      type_description_hash: 
        RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e
  version: 9
