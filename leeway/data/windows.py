"""Encoder/decoder windows and their folds, for every dataset (paper §III-A, Algorithm 2, §IV-B):
leave one object (the lake) or one object type (a drifter set) out.

Per object the numeric features are down-sampled by ``[::t_h]`` and cut into windows
(Eqs. inseq, outseq, tf):

    X^e_i   = X[i : i + l_e]                          encoder inputs
    Y^out_i = Y[i + l_e : i + l_e + l_d]               decoder targets
    Y^d_i   = [0; Y[i + l_e : i + l_e + l_d - 1]]      teacher forcing, zero start token

giving N' - (l_e + l_d) + 1 windows for a down-sampled series of N' samples.  The forecast
origin t0 of a window is its last encoder step; the encoder sees nothing after t0 (the features
are causal, :mod:`leeway.data.features`).

Splits (``protocol``):

* ``paper`` -- exactly Algorithm 2: the 15 Table I inputs (+ the 384-d embedding), absolute
  drift targets, a zero start token.  Such a model never sees where the object is.
* ``forecast`` -- what a search planner has: the same inputs plus the observed track up to
  the forecast origin (positions relative to the position at the origin), and targets that are
  displacements from that position, so the zero start token means "here, now".
* ``paper_random`` (ablation) -- the ``paper`` inputs, but the held-out object's windows split
  by a seeded coin flip instead of in time: overlapping neighbours (9 of 10 target steps shared)
  land on both sides.  A study of how the paper's Table IV numbers can arise, never our result.
* ``paper_purged`` (ablation) -- the same, with the held-out object's windows cut into
  ``purge_block`` equal blocks of consecutive windows, half of them (at random) training, and
  every test window closer than l_e + l_d steps to a training window dropped: a random split
  without shared samples.
* ``paper_random_clock`` (ablation) -- the ``paper_random`` windows and split exactly, but the
  networks also read the clock ``time_s`` (time since the record's start), which the lake's objects
  share: with it a network can look up where a neighbouring training window of the same object
  was at that time.  What the paper's Table IV numbers plausibly need (a study, never our result).

One builder serves every dataset (:func:`build_windows`): a source gives its **tracks** (the
lake's object records, a drifter set's track segments, :class:`Track`), its catalogue's
embeddings and force factors, and a :class:`WindowSpec` naming the inputs and the **fold rule**
(:data:`FOLD_RULES`).  Fold k holds out object k; under ``own_history`` it trains on the other
objects and on part of object k (the windows that end within its first ``train_fraction``; test:
those that start after; windows straddling the boundary are used by neither); ``random`` and
``purged`` split object k's own windows as above; ``leave_type_out`` tests on every window of
type k and trains on the other types alone, less their windows within ``purge_km`` of a test
window at an overlapping time (:func:`purge_nearby`: drifters released together share the water);
with ``validation = "type"`` (nested leave-type-out, :func:`validation_types`) type k + 1's windows
are fold k's validation (role ``VALID``), never trained on, and the purge keeps them away from the
test and the training windows away from them.
A track's origins are observed fixes only (a sample
filled across a gap is never an origin), and ``window_start`` counts on one axis per object with
a gap of l_e + l_d between its tracks, so the trainers' validation slice never shares a sample
with a training window.  Under ``own_history`` the other objects' windows whose targets reach
into the fold's test period are purged (:func:`purge_concurrent`): objects side by side share
the weather, and their future is the held-out object's.  Standardisation statistics come from each fold's training windows only.
Augmentation: one copy of every window's numeric inputs with +-``augment`` uniform
multiplicative noise (the embedding and the targets untouched), which doubles any fold's
training set.

Forcing after the origin (for the rollouts of one-step models and the baselines) is stored per
**forcing-forecast mode** (``FORCING_MODES``): ``hindcast`` (the observed forcing: a perfect
forecast, always labelled so) and ``persistence`` (the wind and current observed at t0 held).
Nothing else after t0 is stored among the inputs; the rollouts rebuild the forces of their
lead times from the forcing mode and their own predicted motion.

The embedding is stored once per object (``embedding``) rather than repeated in every window
step: p = 399 (paper) = 15 numeric + 384 embedding is assembled at batch time.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, replace

import numpy as np
import xarray as xr

from leeway.data.features import FORCE_FACTORS, NUMERIC_FEATURES, causal_velocity, force_factors, table_i_rows
from leeway.errors import ArtifactError, ParamsError

log = logging.getLogger("leeway.data.windows")

PROTOCOLS = ("paper", "forecast")
ABLATIONS = ("paper_random", "paper_purged", "paper_random_clock")
INPUTS = {"paper": "paper", "forecast": "forecast", "paper_random": "paper", "paper_purged": "paper",
          "paper_random_clock": "paper"}
# the split studies whose networks also read the shared clock (time_s), and the split each copies
CLOCK_PROTOCOLS = {"paper_random_clock": "paper_random"}
FORCING_MODES = ("hindcast", "persistence")
FORCING = ("wind_east_mps", "wind_north_mps", "current_east_mps", "current_north_mps")
# quantities whose integrals after the origin the physics baselines and the curve fit use
INTEGRANDS = ("current", "wind", "wind_unit", "wind_cross", "wind_unit_cross")
TRACK_FEATURES = ("track_east_rel_m", "track_north_rel_m")
UNUSED, TRAIN, TEST, VALID = 0, 1, 2, 3
VALIDATION_RULES = ("slice", "type")


def integrands(wind: np.ndarray, current: np.ndarray) -> np.ndarray:
    """(..., 5, 2): current, wind, the downwind unit vector, and both rotated 90 deg clockwise
    (crosswind to the right of downwind) -- the terms of a leeway model."""
    speed = np.hypot(wind[..., 0], wind[..., 1])[..., None]
    unit = np.where(speed > 1e-9, wind / np.maximum(speed, 1e-9), 0.0)
    right = lambda v: np.stack([v[..., 1], -v[..., 0]], axis=-1)
    return np.stack([current, wind, unit, right(wind), right(unit)], axis=-2)


FOLD_RULES = ("own_history", "random", "purged", "leave_type_out", "leave_sessions_out")
# protocol -> (inputs, fold rule): the lake's protocols and the drifter sets' are input choices and
# fold rules of one builder, not two code paths
PROTOCOL_RULES = {"paper": ("paper", "own_history"), "forecast": ("forecast", "own_history"),
                  "paper_random": ("paper", "random"), "paper_purged": ("paper", "purged"),
                  "paper_random_clock": ("paper", "random")}


def own_roles(starts: np.ndarray, n: int, l_e: int, l_d: int, rule: str, train_fraction: float,
              rng: np.random.Generator, purge_block: int) -> np.ndarray:
    """Roles (UNUSED / TRAIN / TEST) of the held-out object's own windows under a fold rule.

    ``own_history``: the windows ending within the first ``train_fraction`` of the series train,
    those starting after test; ``random``: a seeded coin flip; ``purged``: ``purge_block`` blocks,
    half training at random, test windows closer than l_e + l_d to a training window dropped;
    ``leave_type_out``: every own window tests (the fold trains on the other objects alone).
    """
    span = l_e + l_d
    if rule in ("leave_type_out", "leave_sessions_out"):      # every own window a test candidate (sessions: see
        return np.full(len(starts), TEST, np.int8)            # session_roles)
    if rule == "own_history":
        half = int(np.floor(train_fraction * n))
        return np.where(starts + span <= half, TRAIN, np.where(starts >= half, TEST, UNUSED))
    if rule == "random":
        return np.where(rng.random(len(starts)) < train_fraction, TRAIN, TEST)
    if rule == "purged":
        block = np.arange(len(starts)) * purge_block // len(starts)
        n_train = int(round(train_fraction * purge_block))
        if not 0 < n_train < purge_block:
            raise ParamsError(f"windows.purge_block = {purge_block} blocks cannot be split {train_fraction:g} "
                             "train / test with both sides non-empty; expected >= 2")
        train_block = np.isin(np.arange(purge_block), rng.permutation(purge_block)[:n_train])
        role = np.where(train_block[block], TRAIN, TEST)
        tr = starts[role == TRAIN]
        if len(tr):
            near = np.abs(starts[:, None] - tr[None, :]).min(axis=1) < span
            role = np.where((role == TEST) & near, UNUSED, role)
        return role
    raise ValueError(f"unknown fold rule {rule!r}; expected one of {FOLD_RULES}")


def window_indices(n: int, l_e: int, l_d: int) -> np.ndarray:
    """Start indices of every full window in a series of ``n`` samples."""
    return np.arange(max(0, n - (l_e + l_d) + 1))


def cut(x: np.ndarray, y: np.ndarray, l_e: int, l_d: int, protocol: str):
    """Windows of one down-sampled series: start indices, numeric encoder inputs, decoder inputs,
    targets and the position at the origin.  Nothing after the origin enters the inputs."""
    inputs = INPUTS.get(protocol)
    if inputs is None:
        raise ValueError(f"unknown protocol {protocol!r}; expected one of {PROTOCOLS + ABLATIONS}")
    starts = window_indices(len(x), l_e, l_d)
    enc_idx = starts[:, None] + np.arange(l_e)
    out_idx = starts[:, None] + l_e + np.arange(l_d)
    x_enc = x[enc_idx]                                   # (W, l_e, F)
    y_out = y[out_idx]                                   # (W, l_d, 2)
    origin = y[starts + l_e - 1]                         # position at the forecast origin
    if inputs == "forecast":
        track = y[enc_idx] - origin[:, None, :]          # observed track, relative to the origin
        x_enc = np.concatenate([x_enc, track], axis=2)
        y_out = y_out - origin[:, None, :]
    y_dec = np.concatenate([np.zeros_like(y_out[:, :1]), y_out[:, :-1]], axis=1)
    return starts, x_enc, y_dec, y_out, origin


def forcing_after_origin(wind: np.ndarray, current: np.ndarray, t: np.ndarray, origin_idx: np.ndarray,
                         lead_idx: np.ndarray):
    """Forcing at the lead times and its integrals since the origin, per forcing-forecast mode.

    Full-rate series ``wind``, ``current`` (N, 2) at times ``t`` (N,); ``origin_idx`` (W,) and
    ``lead_idx`` (W, L) full-rate indices.  Returns ``forcing`` (W, mode, L, 4) and ``integral``
    (W, mode, L, 5, 2) [m]: ``hindcast`` from the observed series (trapezoidal), ``persistence``
    from the values at the origin held.
    """
    q = integrands(wind, current)                                     # (N, 5, 2)
    inc = 0.5 * (q[1:] + q[:-1]) * np.diff(t)[:, None, None]
    cum = np.concatenate([np.zeros_like(q[:1]), np.cumsum(inc, axis=0)])
    tau = t[lead_idx] - t[origin_idx][:, None]                        # (W, L)
    hind_int = cum[lead_idx] - cum[origin_idx][:, None]
    pers_int = q[origin_idx][:, None] * tau[:, :, None, None]
    f = np.concatenate([wind, current], axis=1)                       # (N, 4)
    hind_f = f[lead_idx]
    pers_f = np.broadcast_to(f[origin_idx][:, None], hind_f.shape)
    return np.stack([hind_f, pers_f], axis=1), np.stack([hind_int, pers_int], axis=1)


@dataclass(frozen=True)
class Track:
    """One trajectory on its sampling grid, the unit the windows are cut from: the lake's object
    record, or one segment of a drifter track.  Everything at the full sampling rate."""

    obj: int                       # index of its object in the catalogue order
    t: np.ndarray                  # (N,) s
    x: np.ndarray                  # (N, 15) Table I numeric inputs
    y: np.ndarray                  # (N, 2) position in the track's east/north frame (m)
    wind: np.ndarray               # (N, 2) m/s
    current: np.ndarray            # (N, 2) m/s
    velocity: np.ndarray           # (N, 2) causal velocity estimate (m/s)
    real: np.ndarray | None = None  # (N,) True at an observed fix; origins are real fixes only
    frame: tuple[float, float] | None = None   # (lat, lon) of the east/north frame's origin (drifter segments)
    session: int | None = None     # a lake campaign's session (None: a source without sessions)


@dataclass(frozen=True)
class WindowSpec:
    """What a windows set is: t_h, l_e, l_d, the inputs (``paper`` / ``forecast``), the fold rule
    (:data:`FOLD_RULES`) and its knobs, the augmentation, and the random streams of the dataset."""

    protocol: str                  # the windows set's name (file name, fold-rule stream)
    t_h: int
    encoder_length: int
    decoder_length: int
    inputs: str = "forecast"
    folds: str = "own_history"
    train_fraction: float = 0.5
    purge_block: int = 40
    augment: float = 0.05
    seed: int = 0
    stream: int = 5                # the dataset's augmentation stream
    text: bool = True              # False: the embedding replaced by zeros (the text ablation)
    short_track: str = "error"     # a track too short for one window: error, or skip (logged)
    purge_km: float | None = None  # leave_type_out: other types' training windows this close to a test one, in time too, unused
    validation: str = "slice"      # slice: the trainers' last slice of each training type; type: another type held out
    session: int | None = None     # the one campaign session the windows set uses (the paper protocols: 0)
    test_sessions: int = 1         # leave_sessions_out: sessions each fold tests on, in turn
    validation_sessions: int = 1   # leave_sessions_out: the sessions after them, each fold's validation
    new_object: bool = False       # leave_sessions_out: fold k trains on neither object k nor k + 1 (its validation)

    def __post_init__(self):
        if self.t_h < 1 or self.encoder_length < 1 or self.decoder_length < 1:
            raise ParamsError(f"windows: t_h, l_e and l_d must be >= 1, got {self.t_h}, {self.encoder_length}, "
                              f"{self.decoder_length}")
        if self.inputs not in PROTOCOLS:
            raise ValueError(f"windows inputs {self.inputs!r}; expected one of {PROTOCOLS}")
        if self.folds not in FOLD_RULES:
            raise ValueError(f"unknown fold rule {self.folds!r}; expected one of {FOLD_RULES}")
        if self.validation not in VALIDATION_RULES or (self.validation == "type" and self.folds != "leave_type_out"):
            raise ValueError(f"validation {self.validation!r} under fold rule {self.folds!r}; expected one of "
                             f"{VALIDATION_RULES} (type: leave_type_out only)")


def _cut_track(tr: Track, stride: int, spec: WindowSpec, j_stream: int) -> dict | None:
    l_e, l_d = spec.encoder_length, spec.decoder_length
    x, y = tr.x[::stride], tr.y[::stride]
    starts, x_enc, y_dec, y_out, origin = cut(x, y, l_e, l_d, spec.inputs)
    o_full = (starts + l_e - 1) * stride                                  # origin, full-rate index
    if tr.real is not None:
        keep = tr.real[o_full]
        starts, x_enc, y_dec, y_out, origin, o_full = (a[keep] for a in (starts, x_enc, y_dec, y_out, origin, o_full))
    if len(starts) == 0:
        return None
    lead_full = o_full[:, None] + np.arange(1, l_d + 1) * stride
    forcing, integral = forcing_after_origin(tr.wind, tr.current, tr.t, o_full, lead_full)
    # int_{first sample}^{t0} of current and wind (the paper-protocol curve fit's regressors)
    q = integrands(tr.wind, tr.current)[:, :2]
    cum = np.concatenate([np.zeros_like(q[:1]), np.cumsum(0.5 * (q[1:] + q[:-1]) * np.diff(tr.t)[:, None, None], 0)])
    rng = np.random.default_rng([spec.seed, 11, spec.t_h, j_stream, _protocol_stream(spec.protocol)])
    own = own_roles(starts, len(x), l_e, l_d, spec.folds, spec.train_fraction, rng, spec.purge_block)
    enc_idx = starts[:, None] + np.arange(l_e)
    if tr.frame is not None:                      # the origin fix on the globe (the purge in space)
        from leeway.geo import LocalFrame

        lat0, lon0, _ = LocalFrame(*tr.frame).to_geodetic(tr.y[o_full, 0], tr.y[o_full, 1])
    else:
        lat0 = lon0 = np.full(len(starts), np.nan)
    return {"lat0": lat0, "lon0": lon0, "obj": np.full(len(starts), tr.obj), "start": starts, "x_enc": x_enc,
            "session": np.full(len(starts), -1 if tr.session is None else tr.session),
            "y_dec": y_dec, "y_out": y_out,
            "origin": origin, "own": own, "forcing": forcing, "integral": integral, "integral_origin": cum[o_full],
            "elapsed_origin": tr.t[o_full] - tr.t[0], "track": y[enc_idx], "v0": tr.velocity[o_full],
            "t0": tr.t[o_full], "n": len(x),
            "target_real": (np.ones(lead_full.shape, bool) if tr.real is None else tr.real[lead_full]).astype(np.int8)}


def purge_concurrent(role: np.ndarray, obj: np.ndarray, t0: np.ndarray, l_e: int, l_d: int, t_h: float,
                     name: str = "windows") -> np.ndarray:
    """Roles with every other object's training window whose targets reach past the start of the
    fold's first test window set unused.

    Under ``own_history`` the objects drift side by side through the same weather: another
    object's window over the test period would teach the fold the held-out object's future (the
    wind gusts and current it met then).  A training window is kept only if its last target
    (t0 + l_d t_h) is at or before the first test window's first encoder sample, on the
    observations' shared clock."""
    role = role.copy()
    dropped = 0
    for k in range(role.shape[0]):
        test = role[k] == TEST
        if not test.any():
            continue
        first = float(np.min(t0[test])) - (l_e - 1) * t_h
        late = (role[k] == TRAIN) & (obj != k) & (t0 + l_d * t_h > first + 1e-6)
        dropped += int(late.sum())
        role[k, late] = UNUSED
    if dropped:
        log.info("%s t_h=%d: %d training windows (summed over folds) of other objects overlap a fold's test period "
                 "in time: not used (purged)", name, t_h, dropped)
    return role


def purge_nearby(role: np.ndarray, obj: np.ndarray, t0: np.ndarray, lat: np.ndarray, lon: np.ndarray, l_e: int,
                 l_d: int, t_h: float, km: float, name: str = "windows") -> np.ndarray:
    """Roles with every other type's training window whose origin lies within ``km`` of a test
    window's origin while their spans (first encoder fix to last target) overlap in time set unused.

    Under ``leave_type_out`` a real campaign releases several types together: a window of another
    type drifting in the same water at the same time carries the held-out type's weather, currents
    and forcing errors, so "an unseen type" would be trained on its own test period.  With a held-out
    validation type (``VALID``) the same rule keeps validation looking like the test: a validation
    window near a test window is unused (it would carry the test's water into the model choice), then
    a training window near a test or a validation window."""
    from scipy.spatial import cKDTree

    if not np.isfinite(lat).all():
        return role
    role = role.copy()
    p = np.radians(np.stack([lat, lon], 1))
    xyz = np.stack([np.cos(p[:, 0]) * np.cos(p[:, 1]), np.cos(p[:, 0]) * np.sin(p[:, 1]), np.sin(p[:, 0])], 1)
    chord = 2.0 * np.sin(0.5 * km / 6371.0)
    span = (l_e - 1 + l_d) * t_h

    def near(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Which windows ``b`` lie within ``km`` of a window ``a`` while their spans overlap in time."""
        if not len(a) or not len(b):
            return np.zeros(len(b), bool)
        nbs = cKDTree(xyz[a]).query_ball_point(xyz[b], chord)
        return np.array([bool(len(nb)) and bool(np.any(np.abs(t0[a[nb]] - t0[w]) < span - 1e-6))
                         for w, nb in zip(b, nbs)])

    key = f"{name.removesuffix('.windows')}.folds.purge_km = {km:g}"
    dropped = {VALID: 0, TRAIN: 0}
    for k in range(role.shape[0]):
        test = np.flatnonzero(role[k] == TEST)
        if not len(test):
            continue
        had_valid = bool((role[k] == VALID).any())
        for code, against in ((VALID, (TEST,)), (TRAIN, (TEST, VALID))):
            b = np.flatnonzero((role[k] == code) & (obj != k))
            hit = near(np.flatnonzero(np.isin(role[k], against)), b)
            role[k, b[hit]] = UNUSED
            dropped[code] += int(hit.sum())
        for code, what in ((TRAIN, "training"), (VALID, "validation")):
            if (code == TRAIN or had_valid) and not (role[k] == code).any():
                raise ParamsError(f"{key}: fold {k} keeps no {what} window (every other type drifted within that "
                                  "distance of its test windows); expected a smaller distance or null")
    log.info("%s t_h=%d: %d training windows (summed over folds) of other types within %g km of a test window while "
             "their spans overlap in time: not used (purged)", name, t_h, dropped[TRAIN], km)
    if dropped[VALID]:
        log.info("%s t_h=%d: %d validation windows (summed over folds) within %g km of a test window while their spans "
                 "overlap in time: not used (purged)", name, t_h, dropped[VALID], km)
    return role


def session_roles(obj: np.ndarray, session: np.ndarray, n_folds: int, spec: WindowSpec,
                  name: str = "windows") -> np.ndarray:
    """Roles of a lake campaign's windows, leave sessions out: the sessions holding windows, in order,
    take turns -- fold k tests object k on the ``test_sessions`` sessions from the k-th group on, stops
    early and chooses on its windows in the ``validation_sessions`` sessions after them, and trains on
    every object's windows in the other sessions.  A test or validation session's windows are never
    trained on in that fold (nor those of the other objects: they are unused), so the test weather is
    unseen.  ``new_object``: fold k trains on neither object k nor object k + 1 (its validation object)
    in any session, so the test object is as unseen as its weather (the CNN's coefficients and the text
    stand in for it)."""
    key = name.removesuffix(".windows") + ".folds" if name.endswith(".windows") else "folds"
    present = np.unique(session[session >= 0])
    n_t, n_v = spec.test_sessions, spec.validation_sessions
    if len(present) < n_t + n_v + 1:
        raise ParamsError(f"{key}.rule = leave_sessions_out with test_sessions {n_t} and validation_sessions {n_v} "
                          f"needs windows of at least {n_t + n_v + 1} campaign sessions; at t_h = {spec.t_h} s "
                          f"{len(present)} hold any ({present.tolist()})")
    if spec.new_object and n_folds < 3:
        raise ParamsError(f"{key}.new_object needs windows of three or more objects (test, validation and training); "
                          f"{n_folds} hold any")
    role = np.zeros((n_folds, len(obj)), np.int8)
    plan = []
    for k in range(n_folds):
        test_s = present[[(k * n_t + i) % len(present) for i in range(n_t)]]
        val_s = present[[(k * n_t + n_t + i) % len(present) for i in range(n_v)]]
        in_test, in_val = np.isin(session, test_s), np.isin(session, val_s)
        train = ~in_test & ~in_val
        v_obj = (k + 1) % n_folds if spec.new_object else k
        if spec.new_object:
            train &= (obj != k) & (obj != v_obj)
        role[k, train] = TRAIN
        role[k, in_val & (obj == v_obj)] = VALID
        role[k, in_test & (obj == k)] = TEST
        for code, what in ((TRAIN, "training"), (VALID, "validation"), (TEST, "test")):
            if not (role[k] == code).any():
                raise ParamsError(f"{key}.rule = leave_sessions_out: fold {k} keeps no {what} window at t_h = "
                                  f"{spec.t_h} s (test sessions {test_s.tolist()}, validation {val_s.tolist()}); "
                                  "expected more sessions or fewer test_sessions / validation_sessions")
        plan.append(f"fold {k}: test {test_s.tolist()}, validation {val_s.tolist()}"
                    + (f" (object {v_obj})" if spec.new_object else ""))
    log.info("%s t_h=%d: leave sessions out%s: %s", name, spec.t_h, ", new object" if spec.new_object else "",
             "; ".join(plan))
    log.info("%s t_h=%d: %d windows (summed over folds) not used: other objects' windows in a fold's test or validation "
             "sessions%s", name, spec.t_h, int((role == UNUSED).sum()),
             ", and the test and validation objects' in its training sessions" if spec.new_object else "")
    return role


def validation_types(role: np.ndarray, obj: np.ndarray, ids: list[str], name: str = "windows") -> np.ndarray:
    """Roles with a nested leave-type-out validation: in fold k the windows of the next type
    (k + 1 mod K) become ``VALID``, so the trainers stop early and the model is chosen on a type
    the fold never trains on, as the test is.  Needs three or more types (test, validation, train)."""
    if len(ids) < 3:
        raise ParamsError(f"{name.removesuffix('.windows')}.folds.validation = type needs windows of three or more "
                          f"object types (test, validation and training); only {ids} hold any")
    role = role.copy()
    for k in range(role.shape[0]):
        role[k, (obj == (k + 1) % len(ids)) & (role[k] == TRAIN)] = VALID
    log.info("%s: nested leave-type-out validation, fold k validates on type k + 1: %s", name,
             ", ".join(f"{ids[k]} on {ids[(k + 1) % len(ids)]}" for k in range(role.shape[0])))
    return role


def _protocol_stream(protocol: str) -> int:
    protocol = CLOCK_PROTOCOLS.get(protocol, protocol)     # the clock study: the same coin flips as its split
    return list(INPUTS).index(protocol) if protocol in INPUTS else len(INPUTS)


def build_windows(tracks: list[Track], ids: list[str], embedding: np.ndarray, force_factor: np.ndarray,
                  spec: WindowSpec, dt: float, extra: dict | None = None, extra_coords: dict | None = None,
                  name: str = "windows") -> xr.Dataset:
    """All windows of every track, their fold roles and per-fold standardisation statistics.

    ``ids`` and ``embedding`` (O, 384), ``force_factor`` (O, 4) are the catalogue's, in its order;
    ``dt`` the tracks' sampling interval; ``extra`` variables (and coordinates) a source adds (the
    drifter sets' segment frames).  Fold k holds out object k under ``spec.folds``; statistics come
    from each fold's training windows only.
    """
    l_e, l_d, t_h = spec.encoder_length, spec.decoder_length, spec.t_h
    stride = int(round(t_h / dt))
    if stride < 1 or abs(stride * dt - t_h) > 1e-6:
        raise ParamsError(f"{name}.t_h = {t_h} s is not a whole number of the observations' {dt:g} s samples")
    parts, offset, short = [], {}, 0
    for s_i, tr in enumerate(tracks):
        part = _cut_track(tr, stride, spec, tr.obj)
        if part is None:
            if spec.short_track == "error":
                raise ParamsError(f"object {ids[tr.obj]}: {len(tr.x[::stride])} samples at {name}.t_h = {t_h} s hold "
                                  f"no window of {name}.encoder_length + decoder_length = {l_e + l_d} steps")
            short += 1
            continue
        part["seg"] = np.full(len(part["start"]), s_i)
        part["start"] = part["start"] + offset.get(tr.obj, 0)   # one axis per object, gaps of l_e + l_d between tracks
        offset[tr.obj] = offset.get(tr.obj, 0) + part["n"] + l_e + l_d
        parts.append(part)
    if short:
        log.info("%s t_h=%d: %d of %d tracks hold no window of %d steps (with an observed fix at the origin); skipped",
                 name, t_h, short, len(tracks), l_e + l_d)
    if not parts:
        raise ParamsError(f"no track holds a window of {name}.encoder_length + decoder_length = {l_e + l_d} "
                          f"steps at t_h = {t_h} s")
    cat = lambda k, dtype=None: np.concatenate([p[k] for p in parts]).astype(dtype or np.float64)
    obj, start, own = cat("obj", np.int32), cat("start", np.int64), cat("own", np.int8)
    x_enc, y_dec, y_out = cat("x_enc", np.float32), cat("y_dec", np.float32), cat("y_out", np.float32)
    present = np.unique(obj)
    if spec.folds == "leave_type_out" and len(present) < 2:
        key = name.removesuffix(".windows") + ".folds.rule" if name.endswith(".windows") else "folds.rule"
        raise ParamsError(f"{key} = leave_type_out needs windows of two or more object types; at t_h = {t_h} s only "
                          f"{[ids[j] for j in present]} hold any (of the catalogue's {len(ids)})")
    if len(present) < len(ids):
        # a type with no usable track makes no fold (an empty fold would score nothing and train on all)
        empty = [ids[j] for j in range(len(ids)) if j not in set(present.tolist())]
        log.info("%s t_h=%d: %d of %d catalogue object types hold no window (%s): they make no fold",
                 name, t_h, len(empty), len(ids), ", ".join(empty))
        remap = np.full(len(ids), -1, np.int32)
        remap[present] = np.arange(len(present), dtype=np.int32)
        obj = remap[obj]
        tracks = [replace(tr, obj=int(remap[tr.obj])) for tr in tracks if remap[tr.obj] >= 0]
        ids = [ids[j] for j in present]
        embedding, force_factor = np.asarray(embedding)[present], np.asarray(force_factor)[present]
        first_dim = lambda dims: dims if isinstance(dims, str) else (dims[0] if dims else None)
        extra = {k: ((v[0], np.asarray(v[1])[present], *v[2:]) if first_dim(v[0]) == "object" else v)
                 for k, v in (extra or {}).items()}
    role = np.where(obj[None, :] == np.arange(len(ids))[:, None], own[None, :], TRAIN).astype(np.int8)
    if spec.folds == "own_history":
        role = purge_concurrent(role, obj, cat("t0"), l_e, l_d, t_h, name)
    if spec.folds == "leave_sessions_out":
        role = session_roles(obj, cat("session", np.int32), len(ids), spec, name)
    if spec.validation == "type":
        role = validation_types(role, obj, ids, name)
    if spec.folds != "own_history" and spec.purge_km is not None:
        role = purge_nearby(role, obj, cat("t0"), cat("lat0"), cat("lon0"), l_e, l_d, t_h, spec.purge_km, name)

    rng = np.random.default_rng([spec.seed, spec.stream, t_h])
    x_aug = (x_enc * (1.0 + rng.uniform(-spec.augment, spec.augment, x_enc.shape))).astype(np.float32)
    n_feat = x_enc.shape[2]
    x_mean, x_std = np.zeros((len(ids), n_feat), np.float32), np.ones((len(ids), n_feat), np.float32)
    y_mean, y_std = np.zeros((len(ids), 2), np.float32), np.ones((len(ids), 2), np.float32)
    for k in range(len(ids)):
        tr = role[k] == TRAIN
        xs = x_enc[tr].reshape(-1, n_feat)
        x_mean[k], sd = xs.mean(axis=0), xs.std(axis=0)
        x_std[k] = np.where(sd > 1e-12, sd, 1.0)      # constant features (mass, gamma of one object)
        ys = y_out[tr].reshape(-1, 2)
        y_mean[k], y_std[k] = ys.mean(axis=0), np.maximum(ys.std(axis=0), 1e-6)

    feats = list(NUMERIC_FEATURES) + (list(TRACK_FEATURES) if spec.inputs == "forecast" else [])
    emb = np.asarray(embedding, np.float32) if spec.text else np.zeros_like(np.asarray(embedding, np.float32))
    first = np.zeros((len(ids), 2), np.float32)
    for tr in reversed(tracks):
        first[tr.obj] = tr.y[0]
    A = lambda u, n: {"units": u, "long_name": n}
    target = "position in the track frame" if spec.inputs == "paper" else "displacement from the position at the forecast origin"
    fold_text = {"own_history": f"hold out object k; train on the others and on the first {spec.train_fraction:g} "
                                "of its own history", "random": "hold out object k; its own windows split at random",
                 "purged": f"hold out object k; its own windows in {spec.purge_block} blocks, half training, purged",
                 "leave_sessions_out": f"hold out object k's windows in {spec.test_sessions} campaign session(s) never "
                                       f"trained on; stop early and choose on {spec.validation_sessions} other "
                                       "held-out session(s)" + ("; object k and its validation object k + 1 never "
                                                                "trained on" if spec.new_object else ""),
                 "leave_type_out": "hold out object type k entirely" + (
                     f"; other types' training windows within {spec.purge_km:g} km of a test window while their spans "
                     "overlap in time not used" if spec.purge_km is not None else "")
                 + ("; fold k validates on type k + 1 (nested)" if spec.validation == "type" else "")}[spec.folds]
    ds = xr.Dataset(
        {
            "x_enc": (("window", "step", "feature"), x_enc, A("various", "encoder inputs X^e (numeric part)")),
            "x_enc_aug": (("window", "step", "feature"), x_aug,
                          A("various", f"X^e with +-{100 * spec.augment:g} % uniform multiplicative noise")),
            "y_dec": (("window", "lead", "xy"), y_dec, A("m", f"teacher-forcing decoder input Y^d ({target})")),
            "y_out": (("window", "lead", "xy"), y_out, A("m", f"decoder target Y^out ({target})")),
            "y_next": (("window", "xy"), y_out[:, 0], A("m", f"one-step-ahead target ({target})")),
            "forcing_lead": (("window", "mode", "lead", "forcing"), cat("forcing", np.float32),
                             A("m s-1", "wind and current at the lead times, per forcing-forecast mode")),
            "forcing_integral": (("window", "mode", "lead", "integrand", "xy"), cat("integral"),
                                 A("m", "integral since the origin of current, wind, downwind unit vector and "
                                        "their crosswind rotations, per forcing-forecast mode")),
            "integral_origin": (("window", "term", "xy"), cat("integral_origin"),
                                A("m", "int v dtau of current and wind from the track's first sample to the origin")),
            "elapsed_origin_s": ("window", cat("elapsed_origin"), A("s", "time since the track's first sample at the origin")),
            "track_enc": (("window", "step", "xy"), cat("track", np.float32),
                          A("m", "observed position at the encoder steps (fixes <= origin)")),
            "origin_velocity": (("window", "xy"), cat("v0", np.float32),
                                A("m s-1", "causal velocity estimate at the origin")),
            "origin": (("window", "xy"), cat("origin", np.float32), A("m", "position at the forecast origin (track frame)")),
            "window_object": ("window", obj, A("1", "index of the window's object")),
            "window_segment": ("window", cat("seg", np.int32), A("1", "index of the window's track")),
            **({"window_session": ("window", cat("session", np.int32), A("1", "campaign session of the window"))}
               if any(tr.session is not None for tr in tracks) else {}),
            "window_start": ("window", start.astype(np.int32),
                             A("1", "first encoder sample, on one axis per object across its tracks")),
            "origin_time_s": ("window", cat("t0"), A("s", "time of the forecast origin (the observations' clock)")),
            "target_observed": (("window", "lead"), cat("target_real", np.int8),
                                A("1", "1 where the target is an observed fix, 0 where the ingest filled it (not scored "
                                       "along tracks)")),
            "role": (("fold", "window"), role, A("1", "0 unused (straddles the split or purged), 1 train, 2 test, "
                                                          "3 validation (a held-out type)")),
            "x_mean": (("fold", "feature"), x_mean, A("various", "encoder input mean of the fold's training windows")),
            "x_std": (("fold", "feature"), x_std, A("various", "encoder input std of the fold's training windows")),
            "y_mean": (("fold", "xy"), y_mean, A("m", "target mean of the fold's training windows")),
            "y_std": (("fold", "xy"), y_std, A("m", "target std of the fold's training windows")),
            "embedding": (("object", "embedding_dim"), emb,
                          A("1", "sentence-transformer embedding of the description"
                                 + ("" if spec.text else " (zeros: the text ablation)"))),
            "force_factor": (("object", "force_term"), np.asarray(force_factor, np.float32),
                             A("N s2 m-2", "1/2 rho C A of air drag, water drag, air lift, water lift")),
            "object_start": (("object", "xy"), first, A("m", "position at the object's first sample")),
            **(extra or {}),
        },
        coords={
            "object": ("object", list(ids), A("1", "object identifier")),
            "fold": ("fold", list(ids), A("1", "held-out object of the fold")),
            "feature": ("feature", feats, A("1", "numeric input name")),
            "mode": ("mode", list(FORCING_MODES), A("1", "forcing-forecast mode after the origin")),
            "forcing": ("forcing", list(FORCING), A("1", "forcing component")),
            "integrand": ("integrand", list(INTEGRANDS), A("1", "integrated quantity")),
            "term": ("term", ["current", "wind"], A("1", "curve-fit regressor: water current or wind")),
            "force_term": ("force_term", list(FORCE_FACTORS), A("1", "force factor")),
            "xy": ("xy", ["east", "north"], A("1", "component")),
            "lead": ("lead", np.arange(1, l_d + 1) * float(t_h), A("s", "lead time after the forecast origin")),
            "step": ("step", np.arange(-l_e + 1, 1) * float(t_h), A("s", "encoder step time relative to the origin")),
            **(extra_coords or {}),
        },
        attrs={"protocol": spec.protocol, "inputs": spec.inputs, "t_h_s": t_h, "encoder_length": l_e,
               "decoder_length": l_d, "augment": spec.augment, "fold_rule": spec.folds, "folds": fold_text,
               "p": n_feat + emb.shape[1],
               **({"train_fraction": spec.train_fraction} if spec.folds not in ("leave_type_out", "leave_sessions_out")
                  else {}),
               **({"test_sessions": spec.test_sessions, "validation_sessions": spec.validation_sessions,
                   "new_object": int(spec.new_object)} if spec.folds == "leave_sessions_out" else {}),
               **({"session": spec.session} if spec.session is not None else {}),
               **({"purge_block": spec.purge_block} if spec.folds == "purged" else {}),
               **({"purge_km": spec.purge_km} if spec.purge_km is not None else {}),
               **({"validation": "type"} if spec.validation == "type" else {})},
    )
    return ds


def windows_from_features(features: xr.Dataset, embeddings: xr.Dataset, t_h: int, l_e: int, l_d: int,
                          protocol: str, train_fraction: float = 0.5, augment: float = 0.05,
                          seed: int = 0, purge_block: int = 40) -> xr.Dataset:
    """The lake's windows: one track per object of a dense (time x object) features dataset, the
    protocol's inputs and fold rule (:data:`PROTOCOL_RULES`)."""
    if protocol not in PROTOCOL_RULES:
        raise ValueError(f"unknown protocol {protocol!r}; expected one of {PROTOCOLS + ABLATIONS}")
    inputs, rule = PROTOCOL_RULES[protocol]
    spec = WindowSpec(protocol, t_h, l_e, l_d, inputs, rule, train_fraction, purge_block, augment, seed, stream=5)
    ids = [str(o) for o in features.object.values]
    emb_ids = [str(o) for o in embeddings.object.values]
    if set(ids) - set(emb_ids):
        raise ArtifactError(f"no text embedding for objects {sorted(set(ids) - set(emb_ids))}")
    t = features.time.values.astype(float)
    vec = lambda f, a, b: np.stack([f[a].values, f[b].values], axis=1)
    tracks = []
    for j, oid in enumerate(ids):
        f = features.sel(object=oid)
        tracks.append(Track(j, t, np.stack([f[n].values for n in NUMERIC_FEATURES], axis=1),
                            vec(f, "drift_east_m", "drift_north_m"), vec(f, "wind_east_mps", "wind_north_mps"),
                            vec(f, "current_east_mps", "current_north_mps"),
                            vec(f, "object_vel_east_mps", "object_vel_north_mps")))
    dt = float(np.median(np.diff(features.time.values)))
    emb = embeddings.sel(object=ids).embedding.values
    return build_windows(tracks, ids, emb, features.force_factor.sel(object=ids).values, spec, dt)


def segment_rows(obs: xr.Dataset) -> list[slice]:
    """The rows of every trajectory of a ragged (``rowSize``) observations dataset."""
    edges = np.concatenate([[0], np.cumsum(obs.rowSize.values)])
    return [slice(int(a), int(b)) for a, b in zip(edges[:-1], edges[1:])]


def select_session(obs: xr.Dataset, session: int, name: str = "windows") -> xr.Dataset:
    """The trajectories of one campaign session of a ragged observations dataset (the rest logged
    and counted, not dropped silently)."""
    keep = obs.session.values == session
    if not keep.any():
        raise ParamsError(f"{name}: the paper protocols run on campaign session {session}, which holds no trajectory "
                          f"(sessions {sorted(set(obs.session.values.tolist()))})")
    rows = np.repeat(keep, obs.rowSize.values)
    log.info("%s: the paper protocols use session %d alone (%d of %d trajectories; the other sessions are the "
             "forecast protocol's)", name, session, int(keep.sum()), keep.size)
    return obs.isel(trajectory=np.flatnonzero(keep), obs=np.flatnonzero(rows))


def obs_seconds(obs: xr.Dataset) -> np.ndarray:
    """The observations' times as seconds since 1970-01-01T00:00:00Z (or as given when numeric)."""
    t = obs.time.values
    if np.issubdtype(t.dtype, np.datetime64):
        return (t.astype("datetime64[ns]") - np.datetime64("1970-01-01T00:00:00", "ns")) / np.timedelta64(1, "s")
    return np.asarray(t, float)


def protocol_spec(protocol: str, folds: str, t_h: int, l_e: int, l_d: int, augment: float = 0.05, seed: int = 0,
                  train_fraction: float = 0.5, purge_block: int = 40, purge_km: float | None = None,
                  validation: str = "slice", test_sessions: int = 1, validation_sessions: int = 1) -> WindowSpec:
    """The :class:`WindowSpec` of a windows set named ``protocol`` under a dataset's fold rule
    ``folds``: ``paper`` / ``forecast`` (the inputs), ``forecast_notext`` (the text ablation),
    ``forecast_new_object`` (leave_sessions_out: the test object never trained on either),
    ``paper_random`` / ``paper_purged`` (split studies of the held-out object's own windows).
    Under ``leave_sessions_out`` (a lake campaign) the paper protocols and the split studies are
    the ``own_history`` ones on session 0 (Table IV), the forecast protocols leave sessions out."""
    new_object = protocol == "forecast_new_object"
    base = "forecast" if new_object else protocol.removesuffix("_notext")
    if base not in PROTOCOL_RULES:
        raise ValueError(f"unknown protocol {protocol!r}; expected one of {PROTOCOLS + ABLATIONS} (or <inputs>_notext, "
                         "forecast_new_object)")
    inputs, rule = PROTOCOL_RULES[base]
    if new_object and folds != "leave_sessions_out":
        raise ParamsError(f"protocol {protocol}: the new-object variant needs the leave_sessions_out fold rule, not "
                          f"{folds}")
    session = None
    if folds == "leave_sessions_out" and inputs == "paper":
        session = 0                               # the paper's single session, split in time as the paper
        folds = "own_history"
    if rule != "own_history":                     # the split studies split the held-out object's own windows
        if folds != "own_history":
            raise ParamsError(f"protocol {protocol}: a split of the held-out object's own windows needs the "
                              f"own_history fold rule, not {folds}")
    else:
        rule = folds
    # the random streams and the short-track rule of the two builders this one replaced (results unchanged)
    stream, short = (5, "error") if folds in ("own_history", "leave_sessions_out") else (13, "skip")
    return WindowSpec(protocol, t_h, l_e, l_d, inputs, rule, train_fraction, purge_block, augment, seed, stream=stream,
                      text=not protocol.endswith("_notext"), short_track=short,
                      purge_km=purge_km if rule == "leave_type_out" else None,
                      validation=validation if rule == "leave_type_out" else "slice", session=session,
                      test_sessions=test_sessions, validation_sessions=validation_sessions, new_object=new_object)


def observation_tracks(obs: xr.Dataset, objects: list, coef: np.ndarray, velocity_window_s: float,
                       velocity_polyorder: int = 1) -> tuple[list[Track], np.ndarray]:
    """The tracks of a ragged CF trajectory observations dataset (:mod:`leeway.data.observations`):
    Table I features per trajectory on its own clock with its object's force factors; and the
    (O, 4) force factors."""
    ids = [o.id for o in objects]
    missing = sorted({str(x) for x in obs.object_type.values} - set(ids))
    if missing:
        raise ArtifactError(f"observations: object types {missing} are not in the catalogue ({ids})")
    dt = float(obs.attrs["sample_interval_s"])
    k = force_factors(coef[:, 0], coef[:, 0], coef[:, 1], coef[:, 1], np.array([o.air_area_m2 for o in objects]),
                      np.array([o.water_area_m2 for o in objects]))
    t_all = obs_seconds(obs)
    otype = [str(x) for x in obs.object_type.values]
    sessions = obs.session.values if "session" in obs else None
    tracks = []
    for s_i, rows in enumerate(segment_rows(obs)):
        j = ids.index(otype[s_i])
        t = t_all[rows]
        y = np.stack([obs.east_m.values[rows], obs.north_m.values[rows]], 1)
        wind = np.stack([obs.wind_east_mps.values[rows], obs.wind_north_mps.values[rows]], 1)
        cur = np.stack([obs.current_east_mps.values[rows], obs.current_north_mps.values[rows]], 1)
        vel = np.stack([causal_velocity(y[:, c], dt, velocity_window_s, velocity_polyorder) for c in range(2)], 1)
        x = table_i_rows(wind, cur, vel, k[j][None], t - t[0], objects[j].mass_kg, objects[j].submersion_rate)
        tracks.append(Track(j, t, x, y, wind, cur, vel, obs.real_fix.values[rows] == 1,
                            (float(obs.origin_lat.values[s_i]), float(obs.origin_lon.values[s_i])),
                            None if sessions is None else int(sessions[s_i])))
    return tracks, k


def windows_from_observations(obs: xr.Dataset, objects: list, coef: np.ndarray, emb: np.ndarray, spec: WindowSpec,
                              velocity_window_s: float = 10800.0, velocity_polyorder: int = 1,
                              name: str = "windows", category_laws: np.ndarray | None = None) -> xr.Dataset:
    """Windows of a ragged CF trajectory observations dataset, one track per trajectory, under
    ``spec`` (:func:`protocol_spec`); ``coef`` (O, 2) the catalogue's C_D, C_L, ``emb`` (O, 384)
    its embeddings, ``category_laws`` (O, 4) the leeway law of each object's SAR category
    (:func:`leeway.models.baselines.category_law`; None: not stored), all in catalogue order."""
    if spec.session is not None and "session" in obs:
        obs = select_session(obs, spec.session, name)
    tracks, k = observation_tracks(obs, objects, coef, velocity_window_s, velocity_polyorder)
    A = lambda u, n: {"units": u, "long_name": n}
    laws = {} if category_laws is None else {"category_law": (
        ("object", "leeway_term"), np.asarray(category_laws, float),
        A("various", "a_d (-), b_d (m/s), a_c (-), b_c (m/s) of the object's leeway category (OpenDrift's table; "
                     "crosswind the mean of both sides, to the right of downwind)"))}
    extra = {**laws,
        "type_cd": ("object", np.asarray(coef[:, 0], float), A("1", "C_D of the object (given or the CNN's)")),
        "type_cl": ("object", np.asarray(coef[:, 1], float), A("1", "C_L of the object (given or the CNN's)")),
        "segment_origin_lat": ("segment", obs.origin_lat.values, A("degrees_north", "latitude of the track frame's origin")),
        "segment_origin_lon": ("segment", obs.origin_lon.values, A("degrees_east", "longitude of the track frame's origin")),
        "segment_track": ("segment", np.array([str(x) for x in obs.track_id.values], dtype=object), A("1", "track of the segment")),
    }
    coords = {"segment": ("segment", [str(x) for x in obs.trajectory_id.values], A("1", "segment identifier"))}
    ds = build_windows(tracks, [o.id for o in objects], emb, k, spec, float(obs.attrs["sample_interval_s"]), extra,
                       coords, name=name)
    ds.attrs["origin_time"] = "seconds since 1970-01-01T00:00:00Z"
    return ds
