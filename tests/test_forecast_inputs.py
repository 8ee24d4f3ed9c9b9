"""`leeway forecast` on what a duty officer is handed: one field missing (a stated fallback), a file
that supplies nothing, times with a UTC offset, a folder a killed run left temporaries in."""

import os
import subprocess
import sys

import numpy as np
import pytest
import xarray as xr
from conftest import REPO

from leeway.cli import main
from leeway.forecast import ForecastRequest, read_fixes, run

EX = REPO / "data" / "examples"
BASE = ["forecast", "--category", "LIFE-RAFT-NB-2", "--fix", str(EX / "fix.csv"), "--hours", "3", "--members", "16"]


def wind_only_csv(tmp_path, wind=(5.0, 1.0)):
    f = tmp_path / "wind.csv"
    f.write_text("time,wind_east_mps,wind_north_mps\n" + "".join(f"2024-06-15T{h:02d}:00:00Z,{wind[0]},{wind[1]}\n"
                                                                 for h in range(11, 20)))
    return f


def point_csv(tmp_path, wind=(5.0, 1.0), cur=(0.0, 0.0)):
    f = tmp_path / "both.csv"
    f.write_text("time,wind_east_mps,wind_north_mps,current_east_mps,current_north_mps\n" + "".join(
        f"2024-06-15T{h:02d}:00:00Z,{wind[0]},{wind[1]},{cur[0]},{cur[1]}\n" for h in range(11, 20)))
    return f


def test_a_wind_only_file_runs_with_a_stated_zero_current(tmp_path, capsys):
    assert main([*BASE, "--forcing", str(wind_only_csv(tmp_path)), "--out-dir", str(tmp_path / "o")]) == 0
    out = capsys.readouterr().out
    assert "current fallback: no current in wind.csv, a constant +0 E +0 N m/s" in out, out
    with xr.open_dataset(tmp_path / "o" / "forecast.nc") as ds:
        assert "fallback: no current" in ds.attrs["forcing_current"] and "fallback" in ds.attrs["summary"]
    # the same forecast as a file holding that zero current explicitly
    same = run(ForecastRequest(fixes=EX / "fix.csv", forcing=point_csv(tmp_path), category="LIFE-RAFT-NB-2", hours=3,
                               members=16))
    with xr.open_dataset(tmp_path / "o" / "forecast.nc") as ds:
        np.testing.assert_allclose(ds.lat.values, same.lat.T, atol=1e-9)


def test_the_fallback_is_a_constant_the_user_gives_or_a_refusal(tmp_path):
    req = dict(fixes=EX / "fix.csv", category="LIFE-RAFT-NB-2", hours=3, members=16)
    given = run(ForecastRequest(forcing=wind_only_csv(tmp_path), current_fallback_mps=(0.1, -0.05), **req))
    explicit = run(ForecastRequest(forcing=point_csv(tmp_path, cur=(0.1, -0.05)), **req))
    np.testing.assert_allclose(given.lat, explicit.lat, atol=1e-9)
    np.testing.assert_allclose(given.lon, explicit.lon, atol=1e-9)
    assert "a constant +0.1 E -0.05 N m/s" in given.forcing.current.source
    with pytest.raises(Exception, match="no current in .*wind.csv"):
        run(ForecastRequest(forcing=wind_only_csv(tmp_path), current_fallback_mps=None, **req))
    fig = given.plot(land=False)
    assert "fallback: no current" in fig.axes[0].get_title()


def test_a_file_that_supplies_nothing_is_refused_even_beside_a_good_one(tmp_path, capsys):
    with xr.open_dataset(EX / "forcing_grid.nc") as ds:
        plain = ds[["uo", "vo"]].rename(uo="u", vo="v").load()
    for v in ("u", "v"):
        plain[v].attrs = {"units": "m s-1"}          # a current with no names: nothing says what it is
    plain.to_netcdf(tmp_path / "plain_uv.nc")
    rc = main([*BASE, "--forcing", str(EX / "forcing_grid.nc"), str(tmp_path / "plain_uv.nc"), "--out-dir",
               str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert rc == 1 and "plain_uv.nc: supplies neither wind nor current" in err, err
    assert not (tmp_path / "o").exists()


def test_times_with_a_utc_offset_are_converted(tmp_path):
    z = read_fixes(EX / "fix.csv")
    lines = (EX / "fix.csv").read_text().splitlines()
    shifted = [lines[0]]
    for ln in lines[1:]:
        t, la, lo = ln.split(",")
        hh = int(t[11:13]) + 2
        shifted.append(f"{t[:11]}{hh:02d}{t[13:-1]}+02:00,{la},{lo}")
    (tmp_path / "fix.csv").write_text("\n".join(shifted) + "\n")
    off = read_fixes(tmp_path / "fix.csv")
    np.testing.assert_array_equal(off[0], z[0])


def test_temporaries_of_a_killed_run_are_removed_by_the_next(tmp_path, capsys):
    out = tmp_path / "o"
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    stale = out / ".forecast.abc123.tmp"
    stale.mkdir(parents=True)
    (stale / "pid").write_text(dead.stdout.strip())
    (stale / "forecast.nc").write_text("half")
    old = out / ".forecast.older.tmp"                  # from before the pid file
    old.mkdir()
    live = out / ".forecast.live.tmp"                  # a writer still running (this process): kept
    live.mkdir()
    (live / "pid").write_text(str(os.getppid()))
    assert main([*BASE, "--forcing", str(EX / "forcing_grid.nc"), "--out-dir", str(out)]) == 0
    assert not stale.exists() and not old.exists() and live.exists()
    assert sorted(p.name for p in out.iterdir() if not p.name.startswith(".")) == sorted(
        f"forecast{e}" for e in (".geojson", ".gpx", ".kml", ".nc", ".png"))


def test_an_output_folder_the_run_made_is_removed_when_it_fails(tmp_path, capsys, monkeypatch):
    import errno

    import leeway.forecast.output as output

    def full(*a, **k):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(output, "write_kml", full)
    out = tmp_path / "new" / "deeper"
    assert main([*BASE, "--forcing", str(EX / "forcing_grid.nc"), "--out-dir", str(out)]) == 1
    assert "none was written" in capsys.readouterr().err
    assert not out.exists()
