# leeway default profile. Every knob is declared (type, range, units, help) in
# leeway/params.py; `leeway params show` lists them, `leeway params check` validates this file.
seed: 20240615

site:                          # origin of the local east/north frame (the dock)
  origin_lat_deg: 33.1130767
  origin_lon_deg: -96.9735092
  lake_height_m: 159.0

instruments:                   # how the instruments encode what they measure
  anemometer_height_m: 2.0066
  wind_speed_full_scale_mps: 100.0
  wind_direction_full_scale_deg: 360.0
  voltage_full_scale_v: 5.0

experiment:                    # the simulated lake experiment (stage simulate_experiment)
  duration_s: 1500.0
  dt_s: 0.05
  start_utc: "2024-06-15T16:00:00Z"
  magnetic_declination_deg: 2.6
  wind_speed_min_mps: 0.8941
  wind_speed_max_mps: 2.2352
  wind_from_deg: 160.0
  wind_turn_deg: 35.0
  gust_intensity: 0.15
  gust_time_s: 8.0
  current_speed_min_mps: 0.0610
  current_speed_max_mps: 0.1219
  current_to_deg: 300.0
  current_turn_deg: 25.0
  current_period_s: 2400.0
  fetch_m: 3000.0               # the wind chop grows over this fetch and lags the wind (docs/data.md)
  sea_spinup_s: 3600.0
  draft_range_m: [0.02, 0.15]  # hidden: the chop's Stokes drift is averaged over an object's draft
  object_gust_intensity: 0.10  # each object's own wind: gusts and veer about the anemometer's
  object_gust_time_s: 5.0
  object_veer_deg: 8.0
  object_veer_time_s: 40.0
  heading_equilibrium_deg: 30.0  # heading dynamics: the objects yaw and jibe (not in the features)
  yaw_time_s: 15.0
  heading_noise_deg: 10.0     # ~3-11 jibes per object in 25 min
  cd_range: [0.6, 1.4]
  cl_abs_max: 0.3
  added_mass_coefficient: 0.5
  release_spacing_m: 4.0
  gps_sigma_m: 0.8
  gps_correlation_s: 90.0
  gps_white_sigma_m: 0.25
  adc_bits: 10
  probe_interval_s: 300.0
  probe_speed_resolution_ftps: 0.1
  probe_direction_sigma_deg: 4.0
  sessions: 8                  # the campaign: session 0 the paper's day, 7 more in their own weather (docs/data.md)
  session_spacing_h: 24.0
  session_wind_from_spread_deg: 90.0     # each session's weather drawn about the paper's:
  session_wind_speed_scale: [0.6, 1.8]   # wind speeds x this
  session_gust_intensity: [0.08, 0.25]
  session_current_to_spread_deg: 90.0
  session_current_speed_scale: [0.5, 1.5]

ingest:                        # a lake dataset's raw logs -> observations.nc (stage ingest@<name>; the logs: its source.raw_dir)
  magnetic_declination_deg: 2.6
  wind_direction_reference: magnetic
  power_law_beta: 0.10
  wind_height_m: 10.0
  sample_interval_s: 1.0
  max_gap_s: 5.0
  max_probe_gap_s: 600.0
  max_object_speed_mps: 5.0    # plausibility: a fix implying more from its predecessor is refused
  max_distance_from_site_m: 10000.0
  max_wind_mps: 40.0
  max_current_mps: 3.0
  max_record_mismatch_s: 60.0  # records start/end this far apart at most ...
  on_short_record: error       # ... else refuse (error) or cut every record to the common span (warn)

cfd:                           # finite-volume Navier-Stokes solver (cfd run, cfd_validate, cfd_label)
  mach: 0.1                    # paper: 0.1
  scheme: implicit             # BDF2 + Newton (steady: pseudo-transient continuation); explicit: SSP-RK3
  dt: 0.05                     # t*, implicit step; paper: 0.05
  newton_tol: 1.0e-4
  newton_max: 20
  ptc_cfl0: 10.0
  ptc_max_steps: 150
  cfl: 0.8                     # explicit only
  float64: true
  limiter_k: 5.0
  t_end: 60.0                  # t/t*; paper: 1000
  t_avg_start: 30.0            # t/t*; paper: 500
  steady_below_re: 47.0
  steady_max_iters: 12000      # explicit only
  steady_tol: 1.0e-8           # residual drop
  steady_force_tol: 1.0e-6
  mesh:
    h_wall: 0.06
    h_near: 0.15
    h_wake: 0.25
    h_far: 2.5
    wake_length: 10.0
    wake_width: 3.0
    upstream: 20.0               # 10/20/12 D: C_D +3.6 % (Re 20), +4 % (Re 40) from the blockage
    downstream: 30.0
    lateral: 25.0

geometries:                    # random primitives (stage geometries)
  n: 40                        # paper: 179
  size_range: [0.6, 1.4]
  aspect_range: [0.3, 0.8]
  image_pixels: 128
  image_extent: 2.5

cfd_label:                     # the Cd/Cl sweep (stage cfd_label)
  reynolds: 30.0               # Re = 30 * size: steady laminar flow (paper profile: 100)
  scheduler_address: ""
  n_workers: 0

cfd_validate:                  # circular cylinder vs literature (stage cfd_validate)
  reynolds: []                 # unsteady cases on the finer mesh below: paper profile (20 min each here)
  h_wall: 0.04
  h_near: 0.12
  h_wake: 0.2
  t_end: 100.0                # unsteady validation and grid-study runs
  t_avg_start: 50.0
  label_mesh_reynolds: [20.0, 40.0]   # steady cases, on the sweep mesh the labels use
  grid_reynolds: [40.0]              # grid-convergence study: the sweep mesh refined twice (Re 100: profiles/validation.yaml)
  grid_levels: 3
  grid_ratio: 1.41421356
  cdcl_reynolds: 100.0         # the paper's Fig. CdCl: circle and ellipse at 0, 30, 40 deg (the sweep's mesh and t_end)
  cdcl_angles: [0.0, 30.0, 40.0]
  cdcl_aspect: 0.5

coefficients:                  # coefficient CNNs, Table III, the objects' Cd/Cl (stage coefficients)
  variants: [lightweight_cnn, cnn_attention_1, cnn_attention_2, cnn_attention_4, cnn_attention_8]
  learning_rate: 0.001
  batch_size: 32
  max_epochs: 200
  patience: 30
  val_fraction: 0.1
  object_size_lref: 1.0
  object_angle_deg: 0.0

train:                         # §IV-B, Table V: drift models, one train stage per model (stage train)
  workers: 0                   # windows sets trained side by side, one process each (0: one per core); not a stage param
  common:
    models: [curve_fit, rnn, tcn, sts_lstm, mm_attention_sts_lstm, mm_sts_transformer]
    max_epochs: 20             # paper: 1000 (profiles/paper.yaml); the forecast protocol stops by epoch ~16 (curves)
    patience: 6                # paper: 30
    steps_per_epoch: 20        # paper: null (one pass over the training pool)
    val_fraction: 0.3          # the last 30 %: a slice of 10 % (the paper's) lies too close to the training weather to warn of overfitting
    val_stride: 4              # early stopping scores every 4th validation window (the model choice: all of them)
  curve_fit:
    terms: [current, wind, time]
  rnn: {learning_rate: 0.001, batch_size: 64}
  tcn: {learning_rate: 0.001, batch_size: 64}
  sts_lstm: {learning_rate: 0.001, batch_size: 32}
  mm_attention_sts_lstm: {learning_rate: 0.001, batch_size: 32}   # Table V: 32, 16
  mm_sts_transformer: {learning_rate: 0.001, batch_size: 32}
opendrift:                     # OpenDrift Leeway categories by kind (objects without their own opendrift_category)
  inflatable: LIFE-RAFT-NB-2   # life-raft, no ballast, no canopy, no drogue
  rigid: SKIFF-2               # skiff, V-hull
calibration:                   # 50/90 % search areas of leeway ensembles on the hold-out (stage calibrate)
  members: 100
ocean:                         # the synthetic ocean drifter set (stage simulate_ocean)
  tracks_per_type: 8
  released_together: 2         # joint releases: track 0 and 1 of every type start side by side in one water
  duration_h: 120.0
  dt_s: 600.0
  start_utc: "2025-03-01T00:00:00Z"
  lat_range: [35.0, 55.0]
  lon_range: [-40.0, -10.0]
  wind_speed_range: [4.0, 12.0]
  synoptic_amp_mps: 4.0
  synoptic_period_h: 72.0
  gust_sigma_mps: 1.0
  gust_time_h: 3.0
  current_speed_range: [0.02, 0.15]
  tide_amp_range: [0.05, 0.25]
  inertial_amp_range: [0.03, 0.12]
  ekman_factor: 0.015
  ekman_damping_days: 4.0      # the wind-driven current spins up and rings at f (slab; docs/data.md)
  fetch_km: 1000.0             # the wind sea grows with the wind's duration (SPM) ...
  stokes_drift: true           # ... and its Stokes drift, averaged over a type's hidden draft, moves the objects
  sea_spinup_h: 48.0
  draft_range_m: [0.2, 1.2]
  unresolved_sigma_mps: 0.02
  unresolved_time_h: 6.0
  cd_range: [0.6, 1.4]         # the simulator's own hidden truth, not the catalogue's
  cl_abs_max: 0.3
  coefficient_spread: 0.1
  jibe_time_h: 12.0
  fix_jitter_s: 120.0
  fix_dropout: 0.03
  outage_probability: 0.3
  outage_h: [3.0, 8.0]
  gps_sigma_m: 15.0
  model_wind_speed_bias: 0.10  # the forcing handed to the forecaster is a model of the truth:
  model_wind_dir_bias_deg: 10.0
  model_wind_timing_error_h: 3.0
  model_wind_noise_mps: 1.0
  model_wind_noise_time_h: 6.0
  model_mean_current_error_mps: 0.03
  model_tide_phase_error_h: 0.75
  model_tide_amp_error: 0.15
  model_inertial_fraction: 0.5
  model_inertial_phase_error_deg: 45.0
  model_current_noise_mps: 0.04
  model_current_noise_time_h: 12.0
datasets:                      # every dataset the windows, train, baselines and evaluate stages run on (one each)
  lake:                        # the (simulated) lake experiment of the paper
    source:                    # its instrument logs (stage simulate_experiment writes them; knobs: ingest)
      kind: lake
      raw_dir: data/raw/lake   # point this at your own logs (formats: docs/data.md)
    catalogue: data/objects.yaml
    coefficients_from: data/coefficients   # C_D/C_L: the coefficient CNN (or the catalogue, if it gives cd and cl)
    windows:                   # Algorithm 2
      t_h: [1, 3, 5, 10]
      encoder_length: 10
      decoder_length: 10
      augment_noise: 0.05
      velocity_window_s: 30.0  # causal: a line through the fixes of the last 30 s
      velocity_polyorder: 1
    folds:                     # leave one object out
      rule: leave_sessions_out # paper protocols: own_history on session 0 (Table IV); forecast: unseen sessions
      test_sessions: 1         # fold k tests object k on session k ...
      validation_sessions: 2   # ... and stops early / chooses on its windows in sessions k + 1, k + 2; trains on the rest
      new_object: true         # also forecast_new_object: objects k and k + 1 never trained on ...
      new_object_t_h: [10]     # ... at the longest horizon (the paper profile: every t_h)
      protocols: [paper, forecast]
      train_fraction: 0.5
      ablations: [paper_random, paper_purged, paper_random_clock]   # split studies of Table IV (labelled so)
      ablation_t_h: [1]
      ablation_models: [mm_attention_sts_lstm]   # the paper's model runs the split studies (paper profile: every network)
      purge_block: 4           # blocks per object in paper_purged, half of them train
      purge_km: null           # leave_type_out only (own_history purges concurrent windows in time already)
      validation: slice        # the paper protocols: early stopping and the model choice on the last val_fraction of each object's training part
      text_ablation: false
    scoring:                   # Table IV: RMSE/MAE/MAPE in metres, block-bootstrap intervals
      metric: rmse_m
      resampling: blocks
      bootstrap_samples: 1000
      bootstrap_block_s: 60.0
      confidence: 0.95
      mape_min_abs_m: 1.0
    baselines:
      leeway_fit_by: kind      # a planner's leeway table per category
      wind_fraction: null
      opendrift_members: 10
      opendrift: true          # OpenDrift's Leeway as a baseline (false: off; the tables say so)
    training:                  # this dataset's epoch budget (null: train.common's; reports/lake/training.md)
      max_epochs: null
      patience: null
  ocean:                       # any drifter dataset: CF trajectory files (README: the drifter format)
    source:
      kind: trajectories
      raw_dir: data/raw/ocean  # point this at a directory of your own files
      sample_interval_s: 3600.0
      snap_tolerance_s: 600.0
      max_gap_s: 7200.0        # one missing hourly fix is filled; longer gaps split a track
      max_speed_mps: 5.0
      grid_phase: utc          # utc: grid times on the hour; track: each track's own phase (fixes at :32 past)
      max_dropped_fraction: 0.25   # the ingest fails when it would drop more of the fixes than this
      wind_power_law_beta: 0.11
    catalogue: data/ocean/catalogue.yaml
    coefficients_from: data/coefficients   # three types give silhouettes, not cd/cl: the CNN (so the CFD) is on the path
    windows:
      t_h: [3600]
      encoder_length: 6
      decoder_length: 24
      augment_noise: 0.05
      velocity_window_s: 10800.0
      velocity_polyorder: 1
    folds:
      rule: leave_type_out
      validation: type         # nested: fold k stops early and chooses on type k + 1, never trained on
      purge_km: 50.0           # another type's window within 50 km of a test window, at the same time: unused
      test_sessions: 1         # leave_sessions_out only (a lake campaign)
      validation_sessions: 1
      new_object: false
      new_object_t_h: null
      protocols: [forecast]
      train_fraction: 0.5
      ablations: []
      ablation_t_h: []
      ablation_models: []
      purge_block: 4
      text_ablation: true      # also train the text models with the embedding removed
    scoring:                   # geodesic separation (km) and Liu-Weisberg skill, whole-track bootstrap
      metric: separation_km
      resampling: tracks
      bootstrap_samples: 1000
      bootstrap_block_s: 60.0
      confidence: 0.95
      mape_min_abs_m: 1.0
    baselines:
      leeway_fit_by: all
      wind_fraction: 0.03
      opendrift_members: 10
      opendrift: true          # OpenDrift's Leeway as a baseline (false: off; the tables say so)
    training:                  # early stopping ends every run inside it (reports/ocean/training.md, the learning curves)
      max_epochs: 40           # 60 / patience 12 measured: nearly the same verdicts (docs/profiles.md)
      patience: 8
