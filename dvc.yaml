# The method of the paper, top to bottom. Each stage declares exactly the params it reads.
stages:
  simulate_experiment:
    # §II-A stand-in: the lake experiment simulated physically, written as raw instrument logs
    cmd: python stages/simulate_experiment.py --raw-dir data/raw/lake --truth data/truth/lake_truth.nc
    deps:
      - stages/simulate_experiment.py
      - leeway/data/lake/simulate.py
      - leeway/data/lake/instruments.py
      - leeway/data/lake/formats.py
      - leeway/drag.py
      - leeway/geo.py
      - leeway/wind.py
      - leeway/data/catalogue.py
      - data/objects.yaml
    params:
      - seed
      - site
      - instruments
      - experiment
    outs:
      - data/raw/lake
      - data/truth/lake_truth.nc

  ingest:
    # §II-A: wind monitor volts, flow-probe readings, GPS fixes -> 10 m wind, current, drift (ENU)
    cmd: python stages/ingest.py --out data/interim/observations.nc --figure reports/figures/observations.png
    deps:
      - stages/ingest.py
      - leeway/plots.py
      - leeway/data/lake/ingest.py
      - leeway/data/lake/formats.py
      - leeway/geo.py
      - leeway/wind.py
      - leeway/data/catalogue.py
      - data/objects.yaml
      - ${ingest.raw_dir}
    params:
      - site
      - instruments
      - ingest
    outs:
      - data/interim/observations.nc
    plots:
      - reports/figures/observations.png:
          cache: false

  geometries:
    # §II-B.1: seeded random primitives of six families -> gmsh meshes + 128x128 images
    cmd: >-
      python stages/geometries.py --mesh-dir data/cfd/meshes --out data/cfd/geometries.nc
      --montage reports/figures/geometries.png --mesh-figure reports/figures/mesh_domain.png
    deps:
      - stages/geometries.py
      - leeway/cfd/geometry.py
      - leeway/cfd/mesh.py
      - leeway/cfd/plots.py
      - leeway/cfd/grid_study.py
      - leeway/plots.py
    params:
      - seed
      - geometries
      - cfd.mesh
    outs:
      - data/cfd/meshes
      - data/cfd/geometries.nc
    plots:
      - reports/figures/geometries.png:
          cache: false
      - reports/figures/mesh_domain.png:
          cache: false

  cfd_validate:
    # §II-B.1: the solver on the circular cylinder at Re 20-150 against published values
    cmd: >-
      python stages/cfd_validate.py --out data/cfd/validation.nc --table reports/cfd_validation.md
      --metrics reports/cfd_validation.json --figure reports/figures/cfd_validation.png
      --grid-table reports/cfd_grid_study.md --grid-figure reports/figures/cfd_grid_study.png
      --store data/cfd/store_validate --cdcl-figure reports/figures/cfd_cdcl.png
    deps:
      - stages/cfd_validate.py
      - leeway/plots.py
      - leeway/cfd
    params:
      - cfd
      - cfd_validate
    outs:
      - data/cfd/validation.nc
      - data/cfd/store_validate:   # the content-addressed case store: kept between runs, reused by key
          persist: true
      - reports/cfd_validation.md:
          cache: false
      - reports/cfd_grid_study.md:
          cache: false
    metrics:
      - reports/cfd_validation.json:
          cache: false
    plots:
      - reports/figures/cfd_validation.png:
          cache: false
      - reports/figures/cfd_grid_study.png:
          cache: false
      - reports/figures/cfd_cdcl.png:
          cache: false

  cfd_label:
    # §II-B.1: every geometry solved at the configured Re (Dask tasks) -> time-averaged Cd, Cl
    cmd: >-
      python stages/cfd_label.py --geometries data/cfd/geometries.nc --mesh-dir data/cfd/meshes
      --out data/cfd/labels.nc --figure reports/figures/cfd_labels.png --store data/cfd/store_label
    deps:
      - stages/cfd_label.py
      - leeway/plots.py
      - leeway/cfd
      - data/cfd/meshes
      - data/cfd/geometries.nc
    params:
      - cfd
      - cfd_label.reynolds
    outs:
      - data/cfd/labels.nc
      - data/cfd/store_label:   # the content-addressed case store: kept between runs, reused by key
          persist: true
    plots:
      - reports/figures/cfd_labels.png:
          cache: false

  coefficients:
    # §II-B.2, §IV-A: CNNs learn image -> (Cd, Cl); Table III; the five objects' coefficients
    cmd: >-
      python stages/coefficients.py --geometries data/cfd/geometries.nc --labels data/cfd/labels.nc
      --weights data/coefficients --out data/coefficients/object_coefficients.nc
      --table reports/table_iii.md --metrics reports/coefficients.json --figures reports/figures
    deps:
      - stages/coefficients.py
      - leeway/plots.py
      - leeway/models/coefficients
      - data/cfd/geometries.nc
      - data/cfd/labels.nc
      - leeway/data/catalogue.py
      - data/objects.yaml
    params:
      - seed
      - coefficients
      - geometries.image_pixels
      - geometries.image_extent
    outs:
      - data/coefficients
      - reports/table_iii.md:
          cache: false
    metrics:
      - reports/coefficients.json:
          cache: false
    plots:
      - reports/figures/cnn_loss_curves.png:
          cache: false
      - reports/figures/cnn_true_vs_predicted.png:
          cache: false
      - reports/figures/object_coefficients.png:
          cache: false

  features:
    # §II-C, Table I: relative velocities, air/water drag and lift, submersion rate -> features.nc
    cmd: >-
      python stages/features.py --observations data/interim/observations.nc
      --coefficients data/coefficients/object_coefficients.nc --out data/features/features.nc
      --figure reports/figures/model_inputs.png
    deps:
      - stages/features.py
      - leeway/data/features.py
      - leeway/drag.py
      - leeway/plots.py
      - data/interim/observations.nc
      - data/coefficients/object_coefficients.nc
      - leeway/data/catalogue.py
      - data/objects.yaml
    params:
      - features
    outs:
      - data/features/features.nc
    plots:
      - reports/figures/model_inputs.png:
          cache: false

  embed:
    # §III-A, Eq. (st): object descriptions -> all-MiniLM-L6-v2 embeddings (offline)
    cmd: python stages/embed.py --out data/features/text_embeddings.nc
    deps:
      - stages/embed.py
      - leeway/data/embeddings.py
      - leeway/data/catalogue.py
      - data/objects.yaml
    outs:
      - data/features/text_embeddings.nc

  windows:
    # §III-A, Algorithm 2, §IV-B: windows per t_h and protocol, leave-one-object-out folds
    matrix:
      t_h: ${windows.t_h}
      protocol: ${windows.protocols}
    cmd: >-
      python stages/windows.py --t-h ${item.t_h} --protocol ${item.protocol}
      --features data/features/features.nc --embeddings data/features/text_embeddings.nc --out-dir data/windows
    deps:
      - stages/windows.py
      - leeway/data/windows.py
      - leeway/data/features.py
      - data/features/features.nc
      - data/features/text_embeddings.nc
    params:
      - seed
      - windows.encoder_length
      - windows.decoder_length
      - windows.train_fraction
      - windows.augment_noise
    outs:
      - data/windows/${item.protocol}_th${item.t_h}.nc

  windows_ablation:
    # split studies of the paper's Table IV: a random and a purged-random split of the held-out object
    matrix:
      t_h: ${windows.ablation_t_h}
      protocol: ${windows.ablations}
    cmd: >-
      python stages/windows.py --t-h ${item.t_h} --protocol ${item.protocol}
      --features data/features/features.nc --embeddings data/features/text_embeddings.nc --out-dir data/windows
    deps:
      - stages/windows.py
      - leeway/data/windows.py
      - leeway/data/features.py
      - data/features/features.nc
      - data/features/text_embeddings.nc
    params:
      - seed
      - windows.encoder_length
      - windows.decoder_length
      - windows.train_fraction
      - windows.augment_noise
      - windows.purge_block
    outs:
      - data/windows/${item.protocol}_th${item.t_h}.nc

  baselines:
    # persistence (naive, least-squares velocity) and the fitted leeway model, on every windows file
    cmd: python stages/baselines.py --windows data/windows --out data/predictions
    deps:
      - stages/baselines.py
      - leeway/models/baselines.py
      - leeway/data/windows.py
      - leeway/io/predictions.py
      - data/windows
      - leeway/data/catalogue.py
      - data/objects.yaml
    params:
      - seed
      - windows
    outs:
      - data/predictions/persistence_naive
      - data/predictions/persistence_ls
      - data/predictions/leeway_fit

  opendrift_leeway:
    # OpenDrift's own Leeway model at every test window's last fix, both forcing modes (main splits)
    cmd: python stages/opendrift_leeway.py --windows data/windows --out data/predictions
    deps:
      - stages/opendrift_leeway.py
      - leeway/models/opendrift_leeway.py
      - leeway/io/predictions.py
      - data/windows
      - leeway/data/catalogue.py
      - data/objects.yaml
    params:
      - seed
      - windows.t_h
      - windows.protocols
      - opendrift
    outs:
      - data/predictions/opendrift_leeway

  calibrate:
    # beyond the paper: do the leeway ensembles' 50/90 % search areas hold the held-out truth?
    cmd: >-
      python stages/calibrate.py --windows data/windows --out data/calibration/leeway_fit.nc
      --table reports/calibration.md --csv reports/calibration.csv --figure reports/figures/calibration.png
    deps:
      - stages/calibrate.py
      - leeway/evaluation/calibration.py
      - leeway/containment.py
      - leeway/objectprop.py
      - leeway/models/baselines.py
      - leeway/data/windows.py
      - leeway/plots.py
      - data/windows
      - leeway/data/catalogue.py
      - data/objects.yaml
    params:
      - seed
      - windows
      - opendrift
      - calibration
    outs:
      - data/calibration/leeway_fit.nc
      - reports/calibration.md:
          cache: false
      - reports/calibration.csv:
          cache: false
    plots:
      - reports/figures/calibration.png:
          cache: false

  train:
    # §IV-B, Table V: one stage per drift model, each training every t_h x protocol x fold
    matrix:
      model: ${train.common.models}
    cmd: >-
      python stages/train.py --model ${item.model} --windows data/windows --models data/models
      --predictions data/predictions --figures reports/figures
    deps:
      - stages/train.py
      - leeway/models/drift
      - leeway/data/features.py
      - leeway/data/windows.py
      - leeway/io/predictions.py
      - leeway/plots.py
      - data/windows
    params:
      - seed
      - windows
      - train.common
      - train.${item.model}
    outs:
      - data/models/${item.model}
      - data/predictions/${item.model}
    plots:
      - reports/figures/train_${item.model}.png:
          cache: false

  evaluate:
    # §IV-B: Table IV, error vs lead time with every baseline and intervals, the headline, split studies
    cmd: python stages/evaluate.py --predictions data/predictions --reports reports --profile profiles/paper.yaml
    deps:
      - stages/evaluate.py
      - leeway/profiles.py
      - profiles/paper.yaml
      - leeway/evaluation
      - leeway/models/baselines.py
      - leeway/plots.py
      - data/predictions
      - leeway/data/catalogue.py
      - data/objects.yaml
    params:
      - seed
      - evaluate
      - windows.t_h
      - windows.protocols
      - windows.ablations
      - windows.ablation_t_h
      - train.common.models
    outs:
      - reports/lead_time:
          cache: false
      - reports/headline.md:
          cache: false
      - reports/ablations.md:
          cache: false
      - reports/table_iv.md:
          cache: false
      - reports/lead_time.md:
          cache: false
      - reports/drift_metrics.csv:
          cache: false
      - reports/README.md:
          cache: false
      - reports/figures/evaluation:
          cache: false
    metrics:
      - reports/metrics.json:
          cache: false

  # ---- beyond the paper: drifter datasets at SAR horizons (hours), leave one type out ----
  simulate_ocean:
    # the synthetic ocean drifter set in the documented format; the forecaster's forcing is a model with stated errors
    cmd: >-
      python stages/simulate_ocean.py --raw-dir data/raw/ocean --truth data/truth/ocean_truth.nc
      --figure reports/figures/ocean_set.png
    deps:
      - stages/simulate_ocean.py
      - leeway/data/drifters/simulate.py
      - leeway/data/catalogue.py
      - leeway/data/drifters/plots.py
      - leeway/drag.py
      - leeway/geo.py
      - data/ocean/catalogue.yaml
    params:
      - seed
      - ocean
      - drifters.catalogue
    outs:
      - data/raw/ocean
      - data/truth/ocean_truth.nc
    plots:
      - reports/figures/ocean_set.png:
          cache: false

  ingest_drifters:
    # CF trajectory files -> ragged observations: the hourly grid, gaps splitting tracks, east/north per segment
    cmd: python stages/ingest_drifters.py --out data/interim/drifter_observations.nc
    deps:
      - stages/ingest_drifters.py
      - leeway/data/drifters/ingest.py
      - leeway/data/drifters/format.py
      - leeway/data/catalogue.py
      - leeway/data/forcing.py
      - leeway/data/readers.py
      - leeway/geo.py
      - leeway/wind.py
      - ${drifters.raw_dir}
      - ${drifters.catalogue}
    params:
      - drifters.raw_dir
      - drifters.catalogue
      - drifters.sample_interval_s
      - drifters.snap_tolerance_s
      - drifters.max_gap_s
      - drifters.max_speed_mps
      - drifters.grid_phase
      - drifters.max_dropped_fraction
      - drifters.wind_power_law_beta
      - drifters.t_h
      - drifters.encoder_length
      - drifters.decoder_length
    outs:
      - data/interim/drifter_observations.nc

  drifter_windows:
    # Table I features per segment, the types' C_D/C_L (CNN or given), text embeddings, leave-one-type-out windows
    cmd: >-
      python stages/drifter_windows.py --observations data/interim/drifter_observations.nc
      --weights data/coefficients/lightweight_cnn.npz --out-dir data/drifters/windows
    deps:
      - stages/drifter_windows.py
      - leeway/data/catalogue.py
      - leeway/models/coefficients
      - leeway/data/features.py
      - leeway/data/windows.py
      - leeway/data/embeddings.py
      - data/interim/drifter_observations.nc
      - data/coefficients
      - ${drifters.catalogue}
    params:
      - seed
      - drifters.catalogue
      - drifters.velocity_window_s
      - drifters.velocity_polyorder
      - drifters.t_h
      - drifters.encoder_length
      - drifters.decoder_length
      - drifters.augment_noise
      - drifters.text_ablation
      - geometries.image_pixels
      - geometries.image_extent
      - coefficients.object_size_lref
      - coefficients.object_angle_deg
    outs:
      - data/drifters/windows

  train_drifters:
    # the paper's drift models on the drifter windows (and without the text embedding: the ablation)
    matrix:
      model: ${drifters.models}
    cmd: >-
      python stages/train.py --model ${item.model} --dataset drifters --windows data/drifters/windows
      --models data/drifters/models --predictions data/drifters/predictions --figures reports/figures/drifters
    deps:
      - stages/train.py
      - leeway/models/drift
      - leeway/data/features.py
      - leeway/data/windows.py
      - leeway/io/predictions.py
      - leeway/plots.py
      - data/drifters/windows
    params:
      - seed
      - drifters.t_h
      - drifters.text_ablation
      - drifters.models
      - train.common
      - train.${item.model}
    outs:
      - data/drifters/models/${item.model}
      - data/drifters/predictions/${item.model}
    plots:
      - reports/figures/drifters/train_${item.model}.png:
          cache: false

  drifter_baselines:
    # persistence, the fitted leeway model, current + a fixed wind fraction, OpenDrift's Leeway per type
    cmd: python stages/drifter_baselines.py --windows data/drifters/windows --out data/drifters/predictions
    deps:
      - stages/drifter_baselines.py
      - leeway/models/baselines.py
      - leeway/models/opendrift_leeway.py
      - leeway/data/catalogue.py
      - leeway/io/predictions.py
      - leeway/data/windows.py
      - data/drifters/windows
      - ${drifters.catalogue}
    params:
      - seed
      - drifters.t_h
      - drifters.catalogue
      - drifters.wind_fraction
      - drifters.opendrift_members
    outs:
      - data/drifters/predictions/persistence_naive
      - data/drifters/predictions/persistence_ls
      - data/drifters/predictions/leeway_fit
      - data/drifters/predictions/wind_fraction
      - data/drifters/predictions/opendrift_leeway

  evaluate_drifters:
    # separation (km) and Liu-Weisberg skill per lead (1-24 h), track-bootstrap intervals, headline, text ablation
    cmd: >-
      python stages/evaluate_drifters.py --windows data/drifters/windows --predictions data/drifters/predictions
      --reports reports/drifters --figure reports/figures/drifters_lead_time.png
    deps:
      - stages/evaluate_drifters.py
      - leeway/evaluation
      - leeway/models/baselines.py
      - leeway/geo.py
      - leeway/plots.py
      - data/drifters/windows
      - data/drifters/predictions
    params:
      - seed
      - drifters.raw_dir
      - drifters.catalogue
      - drifters.t_h
      - drifters.models
      - drifters.text_ablation
      - drifters.wind_fraction
      - drifters.bootstrap_samples
      - drifters.confidence
    outs:
      - reports/drifters:
          cache: false
    plots:
      - reports/figures/drifters_lead_time.png:
          cache: false

# `dvc plots show`: RMSE vs lead per protocol and t_h (one file each), one line per forecaster
plots:
  - reports/lead_time:
      x: lead_s
      y: [curve_fit, rnn, tcn, sts_lstm, mm_attention_sts_lstm, mm_sts_transformer,
          persistence_naive, persistence_ls, leeway_fit, opendrift_leeway]
      x_label: lead time (s)
      y_label: RMSE (m)
      template: linear
