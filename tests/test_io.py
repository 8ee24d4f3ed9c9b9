import os
import time

import numpy as np
import pytest
import xarray as xr

from leeway.io import (
    ArtifactError,
    atomic_directory,
    atomic_path,
    atomic_write_text,
    provenance,
    read_dataset,
    write_dataset,
)


def sample():
    return xr.Dataset(
        {"speed": ("time", np.linspace(0, 1, 5), {"units": "m s-1", "long_name": "speed"})},
        coords={"time": ("time", np.arange(5.0), {"units": "s", "long_name": "time"})})


def test_roundtrip_with_provenance(tmp_path):
    path = tmp_path / "a.nc"
    write_dataset(sample(), path, provenance("test", "abc123"))
    ds = read_dataset(path, variables=["speed"], dims=["time"])
    np.testing.assert_array_equal(ds.speed.values, np.linspace(0, 1, 5))
    assert ds.attrs["stage"] == "test" and ds.attrs["params_hash"] == "abc123"
    assert "leeway_version" in ds.attrs and "git_revision" not in ds.attrs   # no revision: early cut-off
    assert "git_revision" in provenance("leeway cfd run", "abc", revision=True)
    assert ds.speed.attrs["units"] == "m s-1"


def test_same_data_same_bytes(tmp_path):
    a, b = tmp_path / "a.nc", tmp_path / "b.nc"
    for p in (a, b):
        write_dataset(sample(), p, provenance("t", "x"))
        time.sleep(1.1)   # HDF5 object timestamps would differ by now
    assert a.read_bytes() == b.read_bytes()


def test_written_files_get_the_users_umask_not_mkstemps_0600(tmp_path):
    old = os.umask(0o022)
    try:
        atomic_write_text(tmp_path / "r.md", "x")
        write_dataset(sample(), tmp_path / "a.nc", provenance("t", "x"))
        with atomic_directory(tmp_path / "d") as d:
            (d / "f").write_text("y")
    finally:
        os.umask(old)
    assert (tmp_path / "r.md").stat().st_mode & 0o777 == 0o644
    assert (tmp_path / "a.nc").stat().st_mode & 0o777 == 0o644
    assert (tmp_path / "d").stat().st_mode & 0o777 == 0o755


def test_undescribed_or_nan_variable_is_refused(tmp_path):
    ds = sample()
    ds["bare"] = ("time", np.zeros(5))
    with pytest.raises(ArtifactError, match=r"bare \(units\), bare \(long_name\)"):
        write_dataset(ds, tmp_path / "x.nc", {})
    ds = sample()
    ds["speed"][2] = np.nan
    with pytest.raises(ArtifactError, match="'speed' holds NaN"):
        write_dataset(ds, tmp_path / "x.nc", {})
    assert not list(tmp_path.iterdir())  # nothing left behind


def test_reader_names_what_is_missing(tmp_path):
    path = tmp_path / "a.nc"
    write_dataset(sample(), path, {})
    with pytest.raises(ArtifactError, match=r"missing variables drift_east_m, wind and dimensions object"):
        read_dataset(path, variables=["speed", "drift_east_m", "wind"], dims=["time", "object"])
    with pytest.raises(ArtifactError, match="not found"):
        read_dataset(tmp_path / "nope.nc")
    (tmp_path / "junk.nc").write_text("not netcdf")
    with pytest.raises(ArtifactError, match="not a readable netCDF"):
        read_dataset(tmp_path / "junk.nc")


def test_atomic_writes_leave_nothing_on_failure(tmp_path):
    target = tmp_path / "out.txt"
    target.write_text("old")
    with pytest.raises(RuntimeError):
        with atomic_path(target) as tmp:
            tmp.write_text("half")
            raise RuntimeError("boom")
    assert target.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["out.txt"]

    d = tmp_path / "logs"
    d.mkdir()
    (d / "keep").write_text("1")
    with pytest.raises(RuntimeError):
        with atomic_directory(d) as tmp:
            (tmp / "new").write_text("2")
            raise RuntimeError("boom")
    assert [p.name for p in d.iterdir()] == ["keep"]
    with atomic_directory(d) as tmp:
        (tmp / "new").write_text("2")
    assert [p.name for p in d.iterdir()] == ["new"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["logs", "out.txt"]


def test_predictions_in_lonlat_round_trip_to_the_local_frame(tmp_path):
    import numpy as np
    import xarray as xr

    from leeway.cli import main
    from leeway.geo import LocalFrame
    from leeway.utc import parse_utc

    rng = np.random.default_rng(0)
    xy = rng.normal(0, 300, (2, 4, 3, 2))
    pred = xr.Dataset({"prediction": (("mode", "window", "lead", "xy"), xy),
                       "truth": (("window", "lead", "xy"), xy[0] + 1.0), "origin": (("window", "xy"), xy[0, :, 0]),
                       "origin_time_s": ("window", parse_utc("2024-06-15T16:00:03Z") + np.array([10.0, 20.0, 30.0, 40.0]))},
                      coords={"mode": ["hindcast", "persistence"], "lead": [1.0, 2.0, 3.0], "xy": ["east", "north"]},
                      attrs={"model": "x"})
    obs = xr.Dataset(attrs={"origin_lat_deg": 33.1, "origin_lon_deg": -97.0, "origin_height_m": 159.0,
                            "start_utc": "2024-06-15T16:00:03Z"})
    pred.to_netcdf(tmp_path / "p.nc")
    obs.to_netcdf(tmp_path / "o.nc")
    assert main(["predictions", "lonlat", str(tmp_path / "p.nc"), "--observations", str(tmp_path / "o.nc"),
                 "--out", str(tmp_path / "g.nc")]) == 0
    g = xr.open_dataset(tmp_path / "g.nc")
    e, n, _ = LocalFrame(33.1, -97.0, 159.0).to_enu(g.truth_lat.values, g.truth_lon.values)
    np.testing.assert_allclose(np.stack([e, n], -1), xy[0] + 1.0, atol=1e-3)
    assert g.truth_lat.attrs["standard_name"] == "latitude" and g.prediction_lon.dims == ("mode", "window", "lead")
    assert str(g.time.values[1, 2]) == "2024-06-15T16:00:26.000000000"
    assert main(["predictions", "lonlat", str(tmp_path / "p.nc"), "--observations", str(tmp_path / "p.nc"),
                 "--out", str(tmp_path / "h.nc")]) == 1
    assert not (tmp_path / "h.nc").exists()
