"""What the lake experiment's instruments would have logged from a simulated run.

* Young 05103V wind monitor: speed and direction as 0-5 V, sampled by a ``adc_bits``
  Arduino ADC at 1 Hz; direction calibrated against magnetic north.
* Global Water flow probe: every ``probe_interval_s`` a speed in ft/s at the display's
  resolution and a direction of travel read against magnetic north with some scatter.
* GPS per object: 1 Hz RMC fixes carrying a slowly varying (Gauss-Markov) error plus
  white jitter, the receiver switched on a few seconds apart, and rare void fixes.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from leeway.data.catalogue import CatalogueObject
from leeway.data.lake.simulate import LakeRun, _ou
from leeway.data.readers.lake_logs import FT_TO_M, parse_utc, rmc_sentence, write_nmea, write_probe_csv, write_wind_csv
from leeway.geo import LocalFrame, vector_to_bearing
from leeway.params import Experiment, Instruments, Site


def _sample(run: LakeRun, series: np.ndarray, times: np.ndarray) -> np.ndarray:
    return np.interp(times, run.env.t, series)


def quantise(volts: np.ndarray, full_scale: float, bits: int) -> np.ndarray:
    """An ADC of ``bits`` over [0, full_scale] volts."""
    levels = 2 ** bits - 1
    return np.round(np.clip(volts, 0, full_scale) / full_scale * levels) / levels * full_scale


def write_raw_logs(run: LakeRun, objects: list[CatalogueObject], site: Site, exp: Experiment,
                   instruments: Instruments, seed: int, out_dir: Path, session: int = 0) -> list[Path]:
    """Write ``wind.csv``, ``flow_probe.csv`` and ``gps_<id>.nmea`` into ``out_dir`` (a campaign's
    session ``session``: its own instrument noise)."""
    rng = np.random.default_rng([seed, 2] if session == 0 else [seed, 2, session])  # stream 2: instrument noise
    t0 = parse_utc(exp.start_utc)
    fs = instruments.voltage_full_scale_v
    written = []

    # wind monitor at 1 Hz, direction the wind comes from, relative to magnetic north
    tw = np.arange(0.0, exp.duration_s + 0.5, 1.0)
    speed = _sample(run, run.env.wind_speed_ref, tw)
    # unwrap before interpolating a bearing
    from_true = np.mod(np.interp(tw, run.env.t, np.unwrap(np.deg2rad(run.env.wind_from_deg))), 2 * np.pi)
    from_mag = np.mod(np.rad2deg(from_true) - exp.magnetic_declination_deg, 360.0)
    speed_v = quantise(speed / instruments.wind_speed_full_scale_mps * fs, fs, exp.adc_bits)
    dir_v = quantise(from_mag / instruments.wind_direction_full_scale_deg * fs, fs, exp.adc_bits)
    write_wind_csv(out_dir / "wind.csv", t0 + tw, speed_v, dir_v)
    written.append(out_dir / "wind.csv")

    # flow probe, by hand every few minutes
    tp = np.arange(0.0, exp.duration_s + 1e-9, exp.probe_interval_s)
    ce, cn = _sample(run, run.current_east, tp), _sample(run, run.current_north, tp)
    cspeed, cto = vector_to_bearing(ce, cn)
    res = exp.probe_speed_resolution_ftps
    speed_ft = np.round(cspeed / FT_TO_M / res) * res
    dir_mag = np.mod(np.round(cto - exp.magnetic_declination_deg
                              + rng.normal(0, exp.probe_direction_sigma_deg, tp.size)), 360.0)
    write_probe_csv(out_dir / "flow_probe.csv", t0 + tp, speed_ft, dir_mag)
    written.append(out_dir / "flow_probe.csv")

    # GPS, one receiver per object
    frame = LocalFrame(site.origin_lat_deg, site.origin_lon_deg, site.lake_height_m)
    for j, obj in enumerate(objects):
        start = int(rng.integers(0, 4))
        tg = np.arange(float(start), exp.duration_s - rng.integers(0, 4) + 0.5, 1.0)
        e = _sample(run, run.east[:, j], tg)
        n = _sample(run, run.north[:, j], tg)
        ve, vn = _sample(run, run.vel_east[:, j], tg), _sample(run, run.vel_north[:, j], tg)
        err = [_ou(rng, tg.size, 1.0, exp.gps_correlation_s, exp.gps_sigma_m)
               + rng.normal(0, exp.gps_white_sigma_m, tg.size) for _ in range(2)]
        lat, lon, _ = frame.to_geodetic(e + err[0], n + err[1])
        sog, cog = vector_to_bearing(ve, vn)
        void = rng.random(tg.size) < 0.002
        void[[0, -1]] = False
        sentences = [rmc_sentence(t0 + t, la, lo, s / 0.514444, c, valid=not bad)
                     for t, la, lo, s, c, bad in zip(tg, lat, lon, sog, cog, void)]
        path = out_dir / f"gps_{obj.id}.nmea"
        write_nmea(path, sentences)
        written.append(path)
    return written
