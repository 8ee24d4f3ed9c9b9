"""The raw log formats of the lake experiment's instruments, written and parsed.

``wind.csv`` -- Young 05103V wind monitor through an Arduino ADC, logged by a Raspberry Pi at 1 Hz::

    timestamp_utc,speed_v,direction_v
    2024-06-15T16:00:00.000Z,0.0781,2.2190

  ``speed_v`` and ``direction_v`` are the two 0-5 V channels; full scale is 100 m/s and
  360 degrees (params ``instruments.*``).  Direction is where the wind blows *from*,
  clockwise from the north the monitor was calibrated against (``ingest.wind_direction_reference``).

``flow_probe.csv`` -- Global Water flow probe, read by hand every 5 minutes::

    timestamp_utc,speed_ftps,direction_deg_magnetic
    2024-06-15T16:00:00Z,0.3,302

  speed in ft/s as the display shows it, direction the current flows *towards* (ribbon),
  read from a phone compass against magnetic north.

``gps_<object id>.nmea`` -- one NMEA 0183 log per object.  ``$GPRMC``/``$GNRMC`` sentences
  give UTC time, date, status (``A`` valid, ``V`` void -- void fixes are skipped),
  latitude and longitude; other sentence types are checked (checksum) and ignored.

Every parser raises :class:`LogError` naming the file, the line and the problem.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

from leeway.errors import LogError
from leeway.utc import format_utc, parse_utc  # noqa: F401  (re-exported: the log formats use them)

FT_TO_M = 0.3048






def _check_after(path, lineno: int, t: float, times: list[float], what: str) -> None:
    """Times must strictly increase: name a duplicated or backwards one."""
    if times and t <= times[-1]:
        kind = "duplicated" if t == times[-1] else "non-monotonic (goes back in time)"
        raise LogError(path, lineno, f"{kind} {what} after {format_utc(times[-1])}")


# ---------------------------------------------------------------- CSV logs

@dataclass(frozen=True)
class CsvLog:
    """A parsed numeric CSV log: POSIX times, columns by name, the source line of each row."""

    path: Path
    time: np.ndarray
    columns: dict[str, np.ndarray]
    lines: np.ndarray


def read_csv_log(path: str | Path, header: tuple[str, ...]) -> CsvLog:
    """Parse ``timestamp_utc,<numeric columns>`` strictly; times must increase."""
    path = Path(path)
    if not path.is_file():
        raise LogError(path, None, "file not found")
    text = path.read_text(errors="replace").splitlines()
    rows = [(i + 1, ln) for i, ln in enumerate(text) if ln.strip() and not ln.lstrip().startswith("#")]
    if not rows:
        raise LogError(path, None, "empty file (expected a header line and data rows)")
    first_line, head = rows[0]
    got = tuple(h.strip() for h in head.split(","))
    if got != header:
        raise LogError(path, first_line, f"header {','.join(got)!r}, expected {','.join(header)!r}")
    if len(rows) == 1:
        raise LogError(path, None, "no data rows after the header")
    times, values, lines = [], [], []
    for lineno, ln in rows[1:]:
        fields = [f.strip() for f in ln.split(",")]
        if len(fields) != len(header):
            raise LogError(path, lineno, f"malformed line: {len(fields)} fields, expected {len(header)}: {ln[:100]!r}"
                           + (f" ({len(ln) - 100} more characters)" if len(ln) > 100 else ""))
        try:
            t = parse_utc(fields[0])
        except ValueError as exc:
            raise LogError(path, lineno, f"bad timestamp: {exc}") from None
        row = []
        for name, f in zip(header[1:], fields[1:]):
            try:
                v = float(f)
            except ValueError:
                raise LogError(path, lineno, f"{name} = {f!r} is not a number") from None
            if not math.isfinite(v):
                raise LogError(path, lineno, f"{name} = {f!r} is not finite")
            row.append(v)
        _check_after(path, lineno, t, times, f"timestamp {fields[0]}")
        times.append(t)
        values.append(row)
        lines.append(lineno)
    arr = np.asarray(values, dtype=float)
    return CsvLog(path, np.asarray(times), {n: arr[:, j] for j, n in enumerate(header[1:])},
                  np.asarray(lines))


WIND_HEADER = ("timestamp_utc", "speed_v", "direction_v")
PROBE_HEADER = ("timestamp_utc", "speed_ftps", "direction_deg_magnetic")


def write_wind_csv(path: Path, posix: np.ndarray, speed_v: np.ndarray, direction_v: np.ndarray) -> None:
    with open(path, "w") as f:
        f.write(",".join(WIND_HEADER) + "\n")
        for t, s, d in zip(posix, speed_v, direction_v):
            f.write(f"{format_utc(t)},{s:.4f},{d:.4f}\n")


def write_probe_csv(path: Path, posix: np.ndarray, speed_ftps: np.ndarray, direction_deg: np.ndarray) -> None:
    with open(path, "w") as f:
        f.write(",".join(PROBE_HEADER) + "\n")
        for t, s, d in zip(posix, speed_ftps, direction_deg):
            f.write(f"{format_utc(t, 0)},{s:.1f},{d:.0f}\n")


# ---------------------------------------------------------------- NMEA

def nmea_checksum(body: str) -> str:
    c = 0
    for ch in body:
        c ^= ord(ch)
    return f"{c:02X}"


def _dm(value_deg: float, deg_digits: int) -> str:
    a = abs(value_deg)
    d = int(a)
    m = (a - d) * 60.0
    if round(m, 6) >= 60.0:
        d, m = d + 1, 0.0
    return f"{d:0{deg_digits}d}{m:09.6f}"


def rmc_sentence(posix: float, lat_deg: float, lon_deg: float, sog_knots: float = 0.0,
                 cog_deg: float = 0.0, valid: bool = True) -> str:
    dt = datetime.fromtimestamp(round(posix, 2), tz=UTC)
    hms = dt.strftime("%H%M%S") + f".{dt.microsecond // 10000:02d}"
    body = ",".join([
        "GPRMC", hms, "A" if valid else "V",
        _dm(lat_deg, 2), "N" if lat_deg >= 0 else "S",
        _dm(lon_deg, 3), "E" if lon_deg >= 0 else "W",
        f"{sog_knots:.2f}", f"{cog_deg:.1f}", dt.strftime("%d%m%y"), "", "", "A"])
    return f"${body}*{nmea_checksum(body)}"


def write_nmea(path: Path, sentences: list[str]) -> None:
    path.write_text("\r\n".join(sentences) + "\r\n")


def _parse_dm(text: str, hemi: str, deg_digits: int, positive: str, negative: str) -> float:
    if len(text) < deg_digits + 2 or hemi not in (positive, negative):
        raise ValueError(f"bad coordinate {text!r} {hemi!r}")
    deg = float(text[:deg_digits])
    minutes = float(text[deg_digits:])
    if not (0 <= minutes < 60):
        raise ValueError(f"minutes {minutes} out of range in {text!r}")
    value = deg + minutes / 60.0
    return value if hemi == positive else -value


@dataclass(frozen=True)
class Track:
    path: Path
    time: np.ndarray
    lat_deg: np.ndarray
    lon_deg: np.ndarray
    lines: np.ndarray


def read_nmea_track(path: str | Path) -> Track:
    """Valid RMC fixes of an NMEA log, with their line numbers; strict on everything else."""
    path = Path(path)
    if not path.is_file():
        raise LogError(path, None, "GPS track not found (expected one gps_<object id>.nmea per object)")
    times, lats, lons, lines = [], [], [], []
    any_line = False
    for lineno, raw in enumerate(path.read_text(errors="replace").splitlines(), start=1):
        ln = raw.strip()
        if not ln:
            continue
        any_line = True
        if not ln.startswith("$") or "*" not in ln:
            raise LogError(path, lineno, f"malformed NMEA sentence (expected $...*hh): {ln[:60]!r}")
        body, _, cs = ln[1:].rpartition("*")
        if nmea_checksum(body) != cs.upper():
            raise LogError(path, lineno, f"NMEA checksum mismatch ({cs!r}, computed {nmea_checksum(body)})")
        f = body.split(",")
        if not f[0].endswith("RMC"):
            continue
        if len(f) < 10:
            raise LogError(path, lineno, f"RMC sentence with {len(f)} fields, expected at least 10")
        if f[2] == "V":
            continue
        if f[2] != "A":
            raise LogError(path, lineno, f"RMC status {f[2]!r}, expected 'A' or 'V'")
        try:
            hms, date = f[1], f[9]
            dt = datetime.strptime(date + hms.split(".")[0], "%d%m%y%H%M%S").replace(tzinfo=UTC)
            frac = float("0." + hms.split(".")[1]) if "." in hms else 0.0
            t = dt.timestamp() + frac
            lat = _parse_dm(f[3], f[4], 2, "N", "S")
            lon = _parse_dm(f[5], f[6], 3, "E", "W")
        except (ValueError, IndexError) as exc:
            raise LogError(path, lineno, f"bad RMC fields: {exc}") from None
        if not (-90 <= lat <= 90 and -180 <= lon <= 180):
            raise LogError(path, lineno, f"position out of range: {lat}, {lon}")
        _check_after(path, lineno, t, times, f"fix time {format_utc(t)}")
        times.append(t)
        lats.append(lat)
        lons.append(lon)
        lines.append(lineno)
    if not any_line:
        raise LogError(path, None, "empty file")
    if not times:
        raise LogError(path, None, "no valid RMC fixes")
    return Track(path, np.asarray(times), np.asarray(lats), np.asarray(lons), np.asarray(lines))
