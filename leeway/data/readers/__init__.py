"""The reader layer: every format the pipeline and the forecast tool read, one module per family,
each refusing bad input with the file, the line or variable, and what was expected.

* :mod:`~leeway.data.readers.lake_logs`: a lake experiment's raw instrument logs (the wind monitor's
  volts, the flow probe's readings, NMEA GPS), and their writers for the simulated campaign;
* :mod:`~leeway.data.readers.drifter_tracks`: CF trajectory files of drifters (one track per file,
  or a CF DSG contiguous ragged array), with their wind and current where the files carry them;
* :mod:`~leeway.data.readers.products`: gridded wind and current as the products come (ERA5, CMEMS,
  GFS, HYCOM, MET Norway, any CF netCDF; projected and rotated-pole grids), into
  :class:`leeway.data.fields.Field`; with :mod:`~leeway.data.readers.grib` (GRIB2) and
  :mod:`~leeway.data.readers.roms` (ROMS C-grids) behind it;
* :mod:`~leeway.data.readers.forcing`: the forecast tool's forcing, a point time series or the
  products above.

What the readers make is turned into the observations contract by the ingests
(:mod:`leeway.data.lake.ingest`, :mod:`leeway.data.drifters.ingest`)."""
