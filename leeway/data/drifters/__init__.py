"""Drifter datasets: CF trajectory files of any number of tracks, with model forcing along them.

* :mod:`leeway.data.readers.drifter_tracks` -- the documented input format (one CF trajectory netCDF per
  track, or a CF DSG file holding many) and its validation;
* :mod:`leeway.data.drifters.ingest` -- tracks onto a regular time grid, gaps splitting them, east/north
  about each segment's own first fix: the ragged observations contract;
* :mod:`leeway.data.drifters.simulate` -- the synthetic ocean set (the forecaster sees *modelled* forcing).

The object types are entries of the one catalogue (:mod:`leeway.data.catalogue`); the windows
come from the one builder (:func:`leeway.data.windows.windows_from_observations`), the scores from
:mod:`leeway.evaluation.tracks`.
"""
