"""Behaviour metrics of recorded runs, used by the figure scripts and `taichi-so sweep`.

All functions take recorded arrays shaped (time, env, ...) and return one value per env.
They measure the paper's claims without looking at plots:
  so2_index          how close C is to a scaled rotation (0 = exactly SO(2) up to scale)
  extent             the radius of the region the base visits
  recurrence         how much of the recent path lies on the path drawn before (1 = a closed,
                     repeating pattern; small = wandering)
  periodicity        the strongest autocorrelation peak of the sensors and its lag
  irregularity       1 - periodicity: near 1 for irregular, near 0 for periodic signals
  classify           a pattern label per env from these numbers
"""
from __future__ import annotations

import numpy as np


def so2_index(C):
    """(|C11 - C22| + |C12 + C21|) / ||C||_F for 2 x 2 matrices C (..., 2, 2), averaged over time."""
    C = np.asarray(C)
    num = np.abs(C[..., 0, 0] - C[..., 1, 1]) + np.abs(C[..., 0, 1] + C[..., 1, 0])
    den = np.sqrt((C ** 2).sum(axis=(-1, -2))) + 1e-300
    return (num / den).mean(axis=0)


def rotation_angle(C):
    """The angle alpha of C ~ rho R(alpha) (time x env)."""
    C = np.asarray(C)
    return np.arctan2(C[..., 1, 0] - C[..., 0, 1], C[..., 0, 0] + C[..., 1, 1])


def extent(xy):
    """Max distance of the path (time, env, 2) from its centroid."""
    xy = np.asarray(xy)
    return np.linalg.norm(xy - xy.mean(axis=0), axis=-1).max(axis=0)


def recurrence(xy, split=0.5, tol=None):
    """Fraction of the points of the second part of the path (time, env, 2) that lie within
    `tol` (default 5% of the extent, at least 5 cm) of a point of the first part."""
    xy = np.asarray(xy)
    n = xy.shape[0]
    k = int(n * split)
    out = np.zeros(xy.shape[1])
    for e in range(xy.shape[1]):
        a, b = xy[:k, e], xy[k:, e]
        t = tol if tol is not None else max(0.05, 0.05 * extent(xy[:, e:e + 1])[0])
        d = np.sqrt(((b[:, None, :] - a[None, :, :]) ** 2).sum(-1)).min(axis=1)
        out[e] = (d < t).mean()
    return out


def autocorrelation(x, max_lag):
    """Normalised autocorrelation of x (time, env, ch) for lags 0..max_lag, averaged over channels."""
    x = np.asarray(x, dtype=float)
    x = x - x.mean(axis=0)
    var = (x ** 2).mean(axis=0) + 1e-300
    n = x.shape[0]
    ac = np.array([((x[: n - L] * x[L:]).mean(axis=0) / var).mean(axis=-1) for L in range(max_lag + 1)])
    return ac  # (lags, env)


def periodicity(x, min_lag, max_lag):
    """(peak, lag): the highest autocorrelation at a local maximum with min_lag <= lag <= max_lag."""
    ac = autocorrelation(x, max_lag)
    peaks, lags = np.zeros(ac.shape[1]), np.zeros(ac.shape[1], dtype=int)
    for e in range(ac.shape[1]):
        a = ac[:, e]
        cand = [L for L in range(max(min_lag, 1), max_lag) if a[L] >= a[L - 1] and a[L] >= a[L + 1]]
        if cand:
            L = max(cand, key=lambda L: a[L])
            peaks[e], lags[e] = a[L], L
    return peaks, lags


def irregularity(x, min_lag, max_lag):
    return 1.0 - periodicity(x, min_lag, max_lag)[0]


def classify(xy, x, dt, min_period=1.0, max_period=60.0):
    """A coarse pattern label per env: 'rest', 'circle' (steady sensors, curved path),
    'straight', 'limit cycle' (periodic sensors and a recurring bounded path) or 'irregular'."""
    xy, x = np.asarray(xy), np.asarray(x)
    speed = np.linalg.norm(np.diff(xy, axis=0), axis=-1).mean(axis=0) / dt
    steady = x.std(axis=0).max(axis=-1) < 0.01
    peak, lag = periodicity(x, int(min_period / dt), min(int(max_period / dt), x.shape[0] // 2 - 2))
    rec = recurrence(xy)
    labels = []
    for e in range(xy.shape[1]):
        if speed[e] < 0.01:
            labels.append("rest")
        elif steady[e]:
            labels.append("circle" if rec[e] > 0.5 else "straight")
        elif peak[e] > 0.7 and rec[e] > 0.5:
            labels.append("limit cycle")
        else:
            labels.append("irregular")
    return labels, dict(speed=speed, steady=steady, periodicity=peak, period=lag * dt, recurrence=rec)
