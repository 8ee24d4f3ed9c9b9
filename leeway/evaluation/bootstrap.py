"""The one bootstrap of the evaluation: intervals per lead, paired across forecasters.

Forecasts from neighbouring origins share most of their errors (overlapping windows, weather
shared along a track), so windows are not independent draws.  A dataset's scoring names its
**resampling unit**: ``blocks`` (the lake: each object's test windows cut into blocks of
consecutive origins ``block_s`` long, resampled per object, as many as it has, with replacement:
stratified, so every held-out object keeps its weight) or ``tracks`` (a drifter set: all
forecasts of a resampled track go together).  :class:`Bootstrap` holds how often each unit is
drawn in each replicate; the same draws serve every forecaster of one windows set, so
differences between two forecasters are paired: a difference is *significant* when its interval
excludes zero.  It gives RMSEs (:meth:`Bootstrap.replicates`) and means (:meth:`Bootstrap.mean`).
"""

from __future__ import annotations

import numpy as np


def block_ids(fold_index: np.ndarray, window_start: np.ndarray, t_h: float, block_s: float) -> np.ndarray:
    """(W,) consecutive integer block id of each window (blocks never span two objects)."""
    per = np.maximum(1, int(round(block_s / t_h)))
    key = fold_index.astype(np.int64) * 10 ** 9 + window_start.astype(np.int64) // per
    _, ids = np.unique(key, return_inverse=True)
    return ids.reshape(-1)


def track_units(track: np.ndarray) -> np.ndarray:
    """(W,) unit id of each window when whole tracks are resampled (ids in sorted track order)."""
    _, ids = np.unique(np.asarray(track).astype(str), return_inverse=True)
    return ids.reshape(-1)


def resample_counts(blocks: np.ndarray, fold_index: np.ndarray | None, n_samples: int, seed) -> np.ndarray:
    """(R, n_blocks) how often each block is drawn in each replicate (stratified by object;
    ``fold_index`` None: one stratum, every unit drawn from all)."""
    n_blocks = int(blocks.max()) + 1
    block_fold = np.zeros(n_blocks, np.int64)
    if fold_index is not None:
        block_fold[blocks] = fold_index
    rng = np.random.default_rng(seed)
    counts = np.zeros((n_samples, n_blocks), np.int32)
    for f in np.unique(block_fold):
        own = np.flatnonzero(block_fold == f)
        draw = rng.integers(0, len(own), (n_samples, len(own)))
        np.add.at(counts, (np.arange(n_samples)[:, None], own[draw]), 1)
    return counts


class Bootstrap:
    """Paired bootstrap replicates for one set of test windows: ``blocks`` (W,) the unit of each
    window, ``counts`` (R, units) how often each unit is drawn per replicate."""

    def __init__(self, blocks: np.ndarray, counts: np.ndarray, level: float):
        self.blocks, self.counts, self.level = blocks, counts, level
        self.n_blocks = counts.shape[1]

    @classmethod
    def over_blocks(cls, fold_index: np.ndarray, window_start: np.ndarray, t_h: float, block_s: float,
                    n_samples: int, level: float, seed) -> Bootstrap:
        blocks = block_ids(fold_index, window_start, t_h, block_s)
        return cls(blocks, resample_counts(blocks, fold_index, n_samples, seed), level)

    @classmethod
    def over_tracks(cls, track: np.ndarray, n_samples: int, level: float, seed) -> Bootstrap:
        units = track_units(track)
        return cls(units, resample_counts(units, None, n_samples, seed), level)

    def _sums(self, values: np.ndarray, select: np.ndarray | None):
        """Per-block sums of ``values`` (W, ...) and counts of their finite entries (nB, ...); NaN
        entries (a target that is no observed fix) count in neither."""
        ok = np.isfinite(values)
        if select is not None:
            ok &= select.astype(bool).reshape((-1,) + (1,) * (values.ndim - 1))
        sums = np.zeros((self.n_blocks,) + values.shape[1:])
        np.add.at(sums, self.blocks, np.where(ok, values, 0.0))
        n = np.zeros((self.n_blocks,) + values.shape[1:])
        np.add.at(n, self.blocks, ok.astype(float))
        return sums, n

    def _resampled(self, values: np.ndarray, select: np.ndarray | None = None):
        """(point mean (...), replicate means (R, ...)) of the finite entries of ``values``."""
        sums, n = self._sums(values, select)
        num = np.tensordot(self.counts, sums, axes=(1, 0))
        den = np.tensordot(self.counts, n, axes=(1, 0))
        return sums.sum(axis=0) / np.maximum(n.sum(axis=0), 1), num / np.maximum(den, 1e-12)

    def replicates(self, sq: np.ndarray, select: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(point RMSE (...), replicate RMSEs (R, ...)) of squared errors ``sq`` (W, ...) over the
        windows ``select`` (default: all); NaN entries (a target that is no observed fix) are left out."""
        point, reps = self._resampled(sq, select)
        return np.sqrt(point), np.sqrt(reps)

    def mean(self, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(point mean (...), replicate means (R, ...)) of ``values`` (W, ...) over windows; NaN
        entries (a target that is no observed fix) are left out of every mean."""
        ok = np.isfinite(values)
        _, reps = self._resampled(values)
        return np.where(ok, values, 0.0).sum(axis=0) / np.maximum(ok.sum(axis=0), 1), reps

    def paired(self, diff: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Mean of per-window differences ``diff`` (W, ...) of two forecasters and its interval."""
        point, reps = self.mean(diff)
        return (point,) + self.interval(reps)

    def interval(self, reps: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        a = (1 - self.level) / 2
        return np.quantile(reps, a, axis=0), np.quantile(reps, 1 - a, axis=0)


def significant_best(points: list[float], reps: list[np.ndarray], level: float) -> int | None:
    """Index of the lowest value if its paired difference to every other excludes zero, else None."""
    finite = [i for i, v in enumerate(points) if np.isfinite(v)]
    if not finite:
        return None
    best = min(finite, key=lambda i: points[i])
    a = (1 - level) / 2
    for i in finite:
        if i != best and np.quantile(reps[best] - reps[i], 1 - a) >= 0:
            return None
    return best
