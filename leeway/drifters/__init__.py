"""Drifter datasets: CF trajectory files of any number of tracks, with model forcing along them.

* :mod:`leeway.drifters.catalogue` -- the object-type catalogue (description, mass, areas, a
  silhouette for the CNN or C_D/C_L given directly, the OpenDrift Leeway category);
* :mod:`leeway.drifters.format` -- the documented input format (one CF trajectory netCDF per
  track, or a CF DSG file holding many) and its validation;
* :mod:`leeway.drifters.ingest` -- tracks onto a regular time grid, gaps splitting them, east/north
  about each segment's own first fix: the ragged observations contract;
* :mod:`leeway.drifters.simulate` -- the synthetic ocean set (the forecaster sees *modelled* forcing);
* :mod:`leeway.drifters.windows` -- Table I features per segment and leave-one-type-out windows
  in the format the drift trainers and baselines read;
* :mod:`leeway.drifters.evaluate` -- separation (great-circle km) and the Liu-Weisberg skill score
  per lead, with track-bootstrap intervals.
"""
