# The method of the paper, top to bottom. Each stage declares exactly the params it reads.
stages:
  check_params:
    # the root: params.yaml validated before any stage runs, so a misspelt key is refused before DVC
    # removes the outputs of the stages it would re-run (the same bytes for every valid file)
    cmd: python stages/check_params.py --out data/params.checked
    deps:
      - stages/check_params.py
      - leeway/params.py
    params:
      - params.yaml:
    outs:
      - data/params.checked

  simulate_experiment:
    # §II-A stand-in: the lake experiment simulated physically, written as raw instrument logs
    cmd: python stages/simulate_experiment.py --raw-dir data/raw/lake --truth data/truth/lake_truth.nc
    deps:
      - data/params.checked        # params.yaml valid (check_params)
      - stages/simulate_experiment.py
      - leeway/data/lake/simulate.py
      - leeway/data/lake/instruments.py
      - leeway/data/readers/lake_logs.py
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

  geometries:
    # §II-B.1: seeded random primitives of six families -> gmsh meshes + 128x128 images
    cmd: >-
      python stages/geometries.py --mesh-dir data/cfd/meshes --out data/cfd/geometries.nc
      --montage reports/figures/geometries.png --mesh-figure reports/figures/mesh_domain.png
    deps:
      - data/params.checked        # params.yaml valid (check_params)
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
      - data/params.checked        # params.yaml valid (check_params)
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
      - data/params.checked        # params.yaml valid (check_params)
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
      - data/params.checked        # params.yaml valid (check_params)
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

  # ---- beyond the paper: drifter datasets at SAR horizons (hours): a source of the same contract ----
  simulate_ocean:
    # the synthetic ocean drifter set in the documented format; the forecaster's forcing is a model with stated errors
    cmd: >-
      python stages/simulate_ocean.py --raw-dir data/raw/ocean --truth data/truth/ocean_truth.nc
      --figure reports/figures/ocean_set.png
    deps:
      - data/params.checked        # params.yaml valid (check_params)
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
      - datasets.ocean.catalogue
    outs:
      - data/raw/ocean
      - data/truth/ocean_truth.nc
    plots:
      - reports/figures/ocean_set.png:
          cache: false

  # ---- every dataset (params.yaml `datasets`): one definition each, run per dataset ----
  ingest:
    # §II-A and beyond: the dataset's raw files (datasets.<name>.source.raw_dir) -> the observations contract (CF
    # trajectories), by the source's kind: a lake's instrument logs (wind monitor volts, flow probe, GPS; Eq. 1) or
    # CF trajectory files on the hourly grid (gaps splitting tracks). One definition for both kinds declares the
    # params of both: a lake-only knob re-runs a trajectory ingest too (a second; the same bytes, nothing after it)
    foreach: ${datasets}
    do:
      cmd: python stages/ingest.py --dataset ${key}
      deps:
        - data/params.checked        # params.yaml valid (check_params)
        - stages/ingest.py
        - leeway/plots.py
        - leeway/data/lake/ingest.py
        - leeway/data/readers/lake_logs.py
        - leeway/data/drifters/ingest.py
        - leeway/data/readers/drifter_tracks.py
        - leeway/data/observations.py
        - leeway/data/catalogue.py
        - leeway/data/fields.py
        - leeway/data/readers/forcing.py
        - leeway/data/readers/products.py
        - leeway/data/readers/grib.py
        - leeway/data/readers/roms.py
        - leeway/utc.py
        - leeway/geo.py
        - leeway/wind.py
        - ${item.source.raw_dir}
        - ${item.catalogue}
      params:
        - site
        - instruments
        - ingest
        - datasets.${key}.source
        - datasets.${key}.catalogue
        - datasets.${key}.windows.t_h              # a trajectory segment is kept when it holds one window
        - datasets.${key}.windows.encoder_length
        - datasets.${key}.windows.decoder_length
      outs:
        - data/${key}/observations.nc
      plots:
        - reports/figures/${key}/observations.png:
            cache: false

  windows:
    # §II-C, §III-A, Algorithm 2: Table I features per track, C_D/C_L (given or the CNN's), text embeddings,
    # windows per t_h and protocol under the dataset's fold rule
    foreach: ${datasets}
    do:
      cmd: python stages/windows.py --dataset ${key}
      deps:
        - data/params.checked        # params.yaml valid (check_params)
        - stages/windows.py
        - leeway/data/windows.py
        - leeway/data/features.py
        - leeway/data/catalogue.py
        - leeway/data/embeddings.py
        - leeway/drag.py
        - leeway/models/coefficients
        - leeway/models/baselines.py    # the objects' category laws (category_laws)
        - leeway/leeway_table.py
        - leeway/plots.py
        - data/${key}/observations.nc
        - ${item.catalogue}
        - ${item.coefficients_from}     # data/coefficients (the CNN, so the CFD) or the catalogue (cd, cl given)
      params:
        - seed
        - opendrift                   # the category of an object without its own (by kind)
        - datasets.${key}.catalogue
        - datasets.${key}.coefficients_from
        - datasets.${key}.windows
        - datasets.${key}.folds
        - geometries.image_pixels
        - geometries.image_extent
        - coefficients.object_size_lref
        - coefficients.object_angle_deg
      outs:
        - data/${key}/windows
      plots:
        - reports/figures/${key}/model_inputs.png:
            cache: false

  baselines:
    # persistence (naive, least squares), the fitted leeway model, the wind-fraction rule, the ridge correction,
    # OpenDrift's Leeway
    foreach: ${datasets}
    do:
      cmd: python stages/baselines.py --dataset ${key}
      deps:
        - data/params.checked        # params.yaml valid (check_params)
        - stages/baselines.py
        - leeway/models/baseline_run.py
        - leeway/models/baselines.py
        - leeway/models/opendrift_leeway.py
        - leeway/models/ridge.py              # the ridge correction, on the networks' inputs and physics:
        - leeway/models/drift/data.py         # their fold data (the windows' variables they read),
        - leeway/models/drift/correction.py   # physics and decoder inputs
        - leeway/leeway_table.py
        - leeway/data/windows.py
        - leeway/data/catalogue.py
        - leeway/io/predictions.py
        - data/${key}/windows
        - ${item.catalogue}
      params:
        - seed
        - datasets.${key}.catalogue
        - datasets.${key}.windows
        - datasets.${key}.folds
        - datasets.${key}.baselines
        - opendrift
        - train.common.val_fraction           # the ridge's penalty is chosen on the networks' validation windows
      outs:
        - data/${key}/baselines

  calibrate:
    # beyond the paper: do the leeway ensembles' 50/90 % search areas hold the held-out truth? (the lake)
    cmd: >-
      python stages/calibrate.py --windows data/lake/windows --out data/calibration/leeway_fit.nc
      --table reports/calibration.md --csv reports/calibration.csv --figure reports/figures/calibration.png
    deps:
      - data/params.checked        # params.yaml valid (check_params)
      - stages/calibrate.py
      - leeway/evaluation/calibration.py
      - leeway/containment.py
      - leeway/leeway_table.py
      - leeway/models/baselines.py
      - leeway/data/windows.py
      - leeway/data/catalogue.py
      - leeway/plots.py
      - data/lake/windows
      - data/objects.yaml
    params:
      - seed
      - datasets.lake.catalogue
      - datasets.lake.windows
      - datasets.lake.folds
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
    # §IV-B, Table V: one stage per dataset and drift model, each training every t_h x protocol x fold
    # (forecast protocol: a learned correction of the fold's physics, the recent-error baseline)
    matrix:
      dataset: ${datasets}
      model: ${train.common.models}
    cmd: python stages/train.py --dataset ${item.dataset} --model ${item.model}
    deps:
      - data/params.checked        # params.yaml valid (check_params)
      - stages/train.py
      - leeway/models/drift
      - leeway/params.py          # which combos and split studies a model trains (Dataset.combos, .trains)
      - leeway/registry.py
      - leeway/data/features.py
      - leeway/data/windows.py
      - leeway/data/catalogue.py
      - leeway/models/baselines.py
      - leeway/models/baseline_run.py
      - leeway/io/predictions.py
      - leeway/plots.py
      - data/${item.dataset}/windows
    params:
      - seed
      - datasets.${item.dataset}.windows
      - datasets.${item.dataset}.folds
      - datasets.${item.dataset}.baselines.leeway_fit_by   # the physics each network corrects
      - datasets.${item.dataset}.training                  # its epoch budget
      - train.common
      - train.${item.model}
    outs:
      - data/${item.dataset}/models/${item.model}
      - data/${item.dataset}/predictions/${item.model}
    plots:
      - reports/figures/${item.dataset}/train_${item.model}.png:
          cache: false

  evaluate:
    # §IV-B: every learned model beside every baseline, with intervals, scored as the dataset says: Table IV,
    # error vs lead, the headline and the split studies (metres), or separation and skill along tracks (km)
    foreach: ${datasets}
    do:
      cmd: python stages/evaluate.py --dataset ${key} --profile profiles/paper.yaml
      deps:
        - data/params.checked        # params.yaml valid (check_params)
        - stages/evaluate.py
        - leeway/evaluation
        - leeway/models/network_ensemble.py     # the ensemble of the networks
        - leeway/models/ridge.py        # the ridge correction's name and label
        - leeway/models/baselines.py
        - leeway/models/baseline_run.py
        - leeway/params.py        # which forecasters each table lists (Dataset.combos, .trains)
        - leeway/registry.py
        - leeway/profiles.py
        - leeway/geo.py
        - leeway/plots.py
        - profiles/paper.yaml
        - data/${key}/windows
        - data/${key}/predictions
        - data/${key}/baselines
        - ${item.catalogue}
      params:
        - seed
        - datasets.${key}
        - train.common.models
      outs:
        - reports/${key}:
            cache: false
        - reports/figures/${key}/evaluation:
            cache: false
      metrics:
        # the headline per forcing mode and t_h: `dvc metrics show`, `dvc metrics diff`, `dvc exp show`
        - reports/metrics/${key}.json:
            cache: false

# `dvc plots show`: error vs lead per dataset, protocol or forcing mode and t_h (one file each), one line per
# forecaster (the lake's paper protocol has no correction baselines, ensemble or ridge: a list of its own)
plots:
  - lake_forecast_protocol:
      x: lead_s
      y:
        reports/lake/lead_time/forecast_th1.csv: &lake_forecast [curve_fit, rnn, tcn, sts_lstm, mm_attention_sts_lstm,
          mm_sts_transformer, ensemble, persistence_naive, persistence_ls, leeway_fit, recent_error, recent_error_own,
          ridge_correction, opendrift_leeway]
        reports/lake/lead_time/forecast_th3.csv: *lake_forecast
        reports/lake/lead_time/forecast_th5.csv: *lake_forecast
        reports/lake/lead_time/forecast_th10.csv: *lake_forecast
      x_label: lead time (s)
      y_label: RMSE (m)
      template: linear
  - lake_paper_protocol:
      x: lead_s
      y:
        reports/lake/lead_time/paper_th1.csv: &lake_paper [curve_fit, rnn, tcn, sts_lstm, mm_attention_sts_lstm,
          mm_sts_transformer, persistence_naive, persistence_ls, leeway_fit, recent_error, recent_error_own,
          opendrift_leeway]
        reports/lake/lead_time/paper_th3.csv: *lake_paper
        reports/lake/lead_time/paper_th5.csv: *lake_paper
        reports/lake/lead_time/paper_th10.csv: *lake_paper
      x_label: lead time (s)
      y_label: RMSE (m)
      template: linear
  - ocean_separation:
      x: lead_h
      y:
        reports/ocean/lead_time/hindcast_th3600.csv: &ocean [curve_fit, rnn, tcn, sts_lstm, mm_attention_sts_lstm,
          mm_sts_transformer, ensemble, persistence_naive, persistence_ls, leeway_fit, recent_error, wind_fraction,
          ridge_correction, opendrift_leeway]
        reports/ocean/lead_time/persistence_th3600.csv: *ocean
      x_label: lead time (h)
      y_label: separation (km)
      template: linear
