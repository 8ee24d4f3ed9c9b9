# The method of the paper, top to bottom. Each stage declares exactly the params it reads.
stages:
  simulate_experiment:
    # §II-A stand-in: the lake experiment simulated physically, written as raw instrument logs
    cmd: python stages/simulate_experiment.py
    deps:
      - stages/simulate_experiment.py
      - leeway/lake/simulate.py
      - leeway/lake/instruments.py
      - leeway/lake/formats.py
      - leeway/forces.py
      - leeway/geo.py
      - leeway/wind.py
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
    cmd: python stages/ingest.py
    deps:
      - stages/ingest.py
      - leeway/lake/ingest.py
      - leeway/lake/formats.py
      - leeway/geo.py
      - leeway/wind.py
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
