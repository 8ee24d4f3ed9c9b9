"""Every kind of bad raw input stops ingest with one message naming the file, line and problem."""

import os
import subprocess
import sys

import pytest
from conftest import REPO

from leeway.data.lake.ingest import ingest
from leeway.data.readers.lake_logs import LogError, nmea_checksum


def run_ingest(raw, params, objects):
    return ingest(raw, objects, params.site, params.instruments, params.ingest)


def edit_line(path, lineno, fn):
    lines = path.read_text().splitlines(keepends=True)
    lines[lineno - 1] = fn(lines[lineno - 1])
    path.write_text("".join(lines))


def expect(raw, params, objects, file, line, pattern):
    with pytest.raises(LogError) as err:
        run_ingest(raw, params, objects)
    assert err.value.path.endswith(file)
    assert err.value.line == line
    assert pattern in str(err.value), str(err.value)
    assert f"{file}:{line}" in str(err.value) if line else file in str(err.value)


def test_clean_logs_ingest(raw_copy, short_params, objects):
    obs = run_ingest(raw_copy, short_params, objects)
    assert obs.sizes["trajectory"] == len(objects) and obs.attrs["featureType"] == "trajectory"


def test_malformed_line(raw_copy, short_params, objects):
    edit_line(raw_copy / "wind.csv", 7, lambda ln: ln.replace(",", ";", 1))
    expect(raw_copy, short_params, objects, "wind.csv", 7, "malformed line")


def test_out_of_range_voltage(raw_copy, short_params, objects):
    edit_line(raw_copy / "wind.csv", 12, lambda ln: ln.rsplit(",", 1)[0] + ",5.2100\n")
    expect(raw_copy, short_params, objects, "wind.csv", 12, "direction_v = 5.21 outside the instrument range")


def test_non_monotonic_and_duplicated_timestamps(raw_copy, short_params, objects):
    path = raw_copy / "wind.csv"
    lines = path.read_text().splitlines(keepends=True)
    lines[20], lines[21] = lines[21], lines[20]  # lines 21 and 22 swapped
    path.write_text("".join(lines))
    expect(raw_copy, short_params, objects, "wind.csv", 22, "non-monotonic")


def test_duplicated_timestamp(raw_copy, short_params, objects):
    path = raw_copy / "flow_probe.csv"
    lines = path.read_text().splitlines(keepends=True)
    stamp = lines[2].split(",")[0]
    lines[3] = stamp + "," + lines[3].split(",", 1)[1]
    path.write_text("".join(lines))
    expect(raw_copy, short_params, objects, "flow_probe.csv", 4, "duplicated timestamp")


def test_gap_longer_than_param(raw_copy, short_params, objects):
    path = raw_copy / "wind.csv"
    lines = path.read_text().splitlines(keepends=True)
    del lines[40:50]  # drops 10 s of 1 Hz records: data line 41 follows line 40's time by 11 s
    path.write_text("".join(lines))
    expect(raw_copy, short_params, objects, "wind.csv", 41, "gap of 11.0 s")


def test_nan_value(raw_copy, short_params, objects):
    edit_line(raw_copy / "flow_probe.csv", 3, lambda ln: ln.replace(",", ",nan,", 1).rsplit(",", 1)[0] + "\n")
    expect(raw_copy, short_params, objects, "flow_probe.csv", 3, "not finite")


def test_missing_object_track(raw_copy, short_params, objects):
    (raw_copy / f"gps_{objects[2].id}.nmea").unlink()
    expect(raw_copy, short_params, objects, f"gps_{objects[2].id}.nmea", None, "GPS track not found")


def test_empty_file(raw_copy, short_params, objects):
    (raw_copy / "flow_probe.csv").write_text("")
    expect(raw_copy, short_params, objects, "flow_probe.csv", None, "empty file")
    (raw_copy / "flow_probe.csv").write_text("timestamp_utc,speed_ftps,direction_deg_magnetic\n")
    expect(raw_copy, short_params, objects, "flow_probe.csv", None, "no data rows")


def test_bad_header(raw_copy, short_params, objects):
    edit_line(raw_copy / "wind.csv", 1, lambda ln: "time,speed,dir\n")
    expect(raw_copy, short_params, objects, "wind.csv", 1, "expected 'timestamp_utc,speed_v,direction_v'")


def test_nmea_checksum_and_garbage(raw_copy, short_params, objects):
    gps = f"gps_{objects[0].id}.nmea"
    edit_line(raw_copy / gps, 5, lambda ln: ln.replace(",A,", ",A,1", 1))
    expect(raw_copy, short_params, objects, gps, 5, "checksum mismatch")
    edit_line(raw_copy / gps, 5, lambda ln: "GPRMC garbage\r\n")
    expect(raw_copy, short_params, objects, gps, 5, "malformed NMEA")


def test_nmea_time_going_back(raw_copy, short_params, objects):
    gps = raw_copy / f"gps_{objects[1].id}.nmea"
    lines = gps.read_text().splitlines(keepends=True)
    lines[9], lines[10] = lines[10], lines[9]
    gps.write_text("".join(lines))
    expect(raw_copy, short_params, objects, gps.name, 11, "non-monotonic")


def test_gps_gap(raw_copy, short_params, objects):
    gps = raw_copy / f"gps_{objects[3].id}.nmea"
    lines = gps.read_text().splitlines(keepends=True)
    del lines[100:108]
    gps.write_text("".join(lines))
    with pytest.raises(LogError, match=r"gps_orange_3d_printed.nmea:101: gap of 9.0 s"):
        run_ingest(raw_copy, short_params, objects)


def test_stage_fails_cleanly_and_writes_nothing(tmp_path, raw_copy):
    """The ingest stage on bad logs: exit 1, one message, no observations.nc, logs untouched."""
    work = tmp_path / "work"
    (work / "data").mkdir(parents=True)
    (work / "data" / "objects.yaml").write_bytes((REPO / "data" / "objects.yaml").read_bytes())
    (work / "params.yaml").write_text((REPO / "params.yaml").read_text()
                                      .replace("raw_dir: data/raw/lake", f"raw_dir: {raw_copy}"))
    edit_line(raw_copy / "wind.csv", 30, lambda ln: ln[:-3] + "x\n")
    before = {f.name: f.read_bytes() for f in raw_copy.iterdir()}
    proc = subprocess.run([sys.executable, str(REPO / "stages" / "ingest.py"), "--dataset", "lake"], cwd=work,
                          capture_output=True, text=True, env={**os.environ, "PYTHONPATH": str(REPO)})
    assert proc.returncode == 1
    assert "leeway ingest: error:" in proc.stderr and "wind.csv:30" in proc.stderr
    assert "Traceback" not in proc.stderr
    assert not (work / "data" / "interim").exists() or not any((work / "data" / "interim").iterdir())
    assert {f.name: f.read_bytes() for f in raw_copy.iterdir()} == before


def test_nmea_checksum_known_value():
    assert nmea_checksum("GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,") == "47"
