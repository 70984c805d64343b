"""Behaviour metrics of recorded runs, used by the figure scripts and `taichi-so sweep`.

All functions take recorded arrays shaped (time, env, ...) and return one value per env.
They measure the paper's claims without looking at plots:
  so2_index          how close C is to a scaled rotation rho R(alpha) (0 = exactly)
  rotation_angle     the alpha of that rotation (0: C is a multiple of I, no rotation at all)
  extent             the radius of the region the base visits
  recurrence         how much of the recent path lies on the path drawn before (1 = a closed,
                     repeating pattern; small = wandering)
  elongation         sqrt of the ratio of the principal variances of the path (1 = isotropic,
                     large = organised along a line)
  periodicity        the strongest autocorrelation peak of a signal and its lag
  irregularity       1 - periodicity: near 1 for irregular, near 0 for periodic signals
  motion             the planar speed and yaw rate of the base, the signals classify reads
  classify           a pattern label per env from these numbers (thresholds in THRESHOLDS)
  rotation_matrices  the rotation matrices of recorded base quaternions (body axes = columns)
  chirality          the mirror-odd share of a 2 x 2 C, C_J / ||C||_F (mirror_odd: C_J itself;
                     chirality_late: the share's mean over the last third)
  growth_rate        the exponential growth rate lambda_J of |C_J(t)| per env and over an ensemble
                     (fit window in GROWTH)
"""
from __future__ import annotations

import numpy as np

# Fixed before the figures were judged; the figure scripts write them next to their results.
# `steady` was calibrated on a known answer: the fixed SO(2) controller's circle under 0.1
# sensor noise (1-s yaw-rate fluctuations of about 30% of the mean) must count as a circle.
THRESHOLDS = dict(
    rest_speed=0.01,        # m/s: mean speed below this is 'rest' (or 'spin' if it turns)
    spin_rate=0.1,          # rad/s: mean |yaw rate| above this at rest is 'spin'
    smooth_s=1.0,           # s: the motion signals are averaged over this window first
    steady=0.5,             # smoothed speed and yaw rate whose std is below this fraction of
                            # their mean magnitude are constant ('circle'/'straight')
    steady_floor=0.1,       # ... the magnitudes count as at least 0.1 m/s and 0.1 rad/s; a steady
                            # motion turning slower than 0.1 rad/s on average is 'straight'
    periodic=0.7,           # autocorrelation peak above this is a periodic signal
    recurrent=0.5,          # half the late path on the earlier path: a closed pattern
    aligned=3.0,            # elongation above this: organised along a line
)
LABELS = ("rest", "spin", "circle", "straight", "circular pattern", "aligned pattern", "irregular")

# The fit window of growth_rate, fixed before any growth rate was measured (issue 29; reasons in
# growth_rate's docstring). Nothing here is retuned after a run.
GROWTH = dict(
    start=1.0 / 3.0,        # the fit uses the samples with t >= t0 + start * (t_end - t0)
    min_points=3,           # fewer finite, nonzero samples in the window than this: NaN
)


def so2_index(C):
    """(|C11 - C22| + |C12 + C21|) / ||C||_F for 2 x 2 matrices C (time, env, 2, 2), averaged over
    time. Note that c*I is a rotation by 0 and scores 0: read it with rotation_angle."""
    C = np.asarray(C)
    num = np.abs(C[..., 0, 0] - C[..., 1, 1]) + np.abs(C[..., 0, 1] + C[..., 1, 0])
    den = np.sqrt((C ** 2).sum(axis=(-1, -2))) + 1e-300
    return (num / den).mean(axis=0)


def rotation_angle(C):
    """The angle alpha of the rotation part of C ~ rho R(alpha), same leading axes as C."""
    C = np.asarray(C)
    return np.arctan2(C[..., 1, 0] - C[..., 0, 1], C[..., 0, 0] + C[..., 1, 1])


def extent(xy):
    """Max distance of the path (time, env, 2) from its centroid."""
    xy = np.asarray(xy)
    return np.linalg.norm(xy - xy.mean(axis=0), axis=-1).max(axis=0)


def elongation(xy):
    """sqrt(lambda_max / lambda_min) of the covariance of the path (time, env, 2)."""
    d = np.asarray(xy) - np.asarray(xy).mean(axis=0)
    cxx, cyy, cxy = (d[..., 0] ** 2).mean(0), (d[..., 1] ** 2).mean(0), (d[..., 0] * d[..., 1]).mean(0)
    tr, det = cxx + cyy, cxx * cyy - cxy ** 2
    disc = np.sqrt(np.maximum(tr ** 2 / 4 - det, 0.0))
    lmax, lmin = tr / 2 + disc, np.maximum(tr / 2 - disc, 0.0)
    ratio = np.where(lmax > 0, lmax / np.maximum(lmin, 1e-12 * np.maximum(lmax, 1e-300)), 1.0)   # a point: 1
    return np.sqrt(ratio)


def _path_cells(p, cell):
    """Grid cells (int64 keys) touched by the polyline p (N, 2), sampled at cell / 2."""
    seg = np.diff(p, axis=0)
    n = np.maximum(np.ceil(np.linalg.norm(seg, axis=1) / (0.5 * cell)).astype(int), 1)
    idx = np.repeat(np.arange(len(seg)), n)
    frac = np.concatenate([np.arange(k) / k for k in n]) if len(seg) else np.zeros(0)
    pts = np.concatenate([p[idx] + frac[:, None] * seg[idx], p[-1:]])
    ij = np.floor(pts / cell).astype(np.int64)
    return ij


def _key(ij):
    return ij[:, 0] * 4_000_037 + ij[:, 1]


def recurrence(xy, split=0.5, tol=None):
    """Fraction of the points of the second part of the path (time, env, 2) that come within
    about `tol` (default 5% of the extent, at least 5 cm) of the path drawn in the first part.
    Distances are measured on a grid of cell tol: a point counts if the earlier path touches
    its cell or one of the 8 around it (so the effective tolerance is between tol and 2.8 tol)."""
    xy = np.asarray(xy, dtype=float)
    n = xy.shape[0]
    k = int(n * split)
    out = np.zeros(xy.shape[1])
    if k < 2 or n - k < 1:
        return out
    for e in range(xy.shape[1]):
        t = tol if tol is not None else max(0.05, 0.05 * extent(xy[:, e:e + 1])[0])
        seen = np.unique(_key(_path_cells(xy[:k, e], t)))
        ij = np.floor(xy[k:, e] / t).astype(np.int64)
        hit = np.zeros(len(ij), dtype=bool)
        for di in (-1, 0, 1):
            for dj in (-1, 0, 1):
                hit |= np.isin(_key(ij + np.array([di, dj])), seen)
        out[e] = hit.mean()
    return out


def autocorrelation(x, max_lag):
    """Normalised autocorrelation of x (time, env, ch) for lags 0..max_lag, averaged over
    channels (each lag's products summed over the overlap, divided by the overlap length)."""
    x = np.asarray(x, dtype=float)
    if x.ndim == 2:
        x = x[..., None]
    x = x - x.mean(axis=0)
    n = x.shape[0]
    max_lag = min(max_lag, n - 1)
    var = (x ** 2).mean(axis=0) + 1e-300
    size = 1 << int(np.ceil(np.log2(2 * n)))
    f = np.fft.rfft(x, n=size, axis=0)
    acov = np.fft.irfft(f * np.conj(f), n=size, axis=0)[: max_lag + 1]
    acov /= (n - np.arange(max_lag + 1))[:, None, None]
    return (acov / var).mean(axis=-1)  # (lags, env)


def periodicity(x, min_lag, max_lag):
    """(peak, lag): the autocorrelation peak of the period of x: among the local maxima with
    min_lag <= lag < max_lag, the first one that reaches 90% of the highest (so a periodic
    signal reports its period, not a multiple of it)."""
    ac = autocorrelation(x, max_lag)
    E = ac.shape[1]
    peaks, lags = np.zeros(E), np.zeros(E, dtype=int)
    lo = max(min_lag, 1)
    if ac.shape[0] < lo + 2:
        return peaks, lags
    a = ac[lo - 1:]
    is_max = (a[1:-1] >= a[:-2]) & (a[1:-1] >= a[2:])
    cand = np.where(is_max, a[1:-1], -np.inf)
    best = cand.max(axis=0)
    ok = np.isfinite(best)
    first = np.argmax(cand >= np.where(best > 0, 0.9 * best, best)[None, :], axis=0)
    peaks[ok] = cand[first, np.arange(E)][ok]
    lags[ok] = first[ok] + lo
    return peaks, lags


def irregularity(x, min_lag, max_lag):
    return 1.0 - periodicity(x, min_lag, max_lag)[0]


def smooth(x, window):
    """Moving average of x (time, ...) over `window` samples (valid part only)."""
    x = np.asarray(x, dtype=float)
    w = int(max(1, min(window, x.shape[0])))
    c = np.cumsum(np.concatenate([np.zeros((1,) + x.shape[1:]), x]), axis=0)
    return (c[w:] - c[:-w]) / w


def motion(base_vel, base_angvel):
    """(time, env, 2): planar speed [m/s] and yaw rate [rad/s] of the base: the physical,
    noise-free description of a planar pattern that classify reads."""
    v, w = np.asarray(base_vel), np.asarray(base_angvel)
    return np.stack([np.linalg.norm(v[..., :2], axis=-1), w[..., 2]], axis=-1)


def classify(xy, signals, dt, min_period=1.0, max_period=60.0):
    """A coarse pattern label per env from the path xy (time, env, 2) and the motion signals
    (time, env, 2) of `motion` (planar speed, yaw rate) recorded every dt seconds. The signals
    are first averaged over THRESHOLDS['smooth_s']. In this order:
      rest / spin       mean speed below rest_speed; 'spin' if it turns on the spot
      circle/straight   steady speed and yaw rate (std < steady x mean magnitude);
                        'circle' if it turns (mean |yaw rate| > steady_floor), else 'straight'
      circular pattern  periodic motion and a recurrent, not elongated path
      aligned pattern   periodic motion on an elongated path (a wiggle organised along a line)
      irregular         everything else
    Returns (labels, numbers) with the numbers behind the labels."""
    xy, x = np.asarray(xy), np.asarray(signals)
    T = THRESHOLDS
    speed = np.linalg.norm(np.diff(xy, axis=0), axis=-1).mean(axis=0) / dt
    turn = np.abs(x[..., 1]).mean(axis=0)
    xs = smooth(x, round(T["smooth_s"] / dt))
    motion_variation = (xs.std(axis=0) / np.maximum(np.abs(xs.mean(axis=0)), T["steady_floor"])).max(axis=-1)
    peak, lag = periodicity(xs, int(min_period / dt), min(int(max_period / dt), xs.shape[0] // 2 - 2))
    rec = recurrence(xy)
    elong = elongation(xy)
    labels = []
    for e in range(xy.shape[1]):
        if speed[e] < T["rest_speed"]:
            labels.append("spin" if turn[e] > T["spin_rate"] else "rest")
        elif motion_variation[e] < T["steady"]:
            labels.append("circle" if abs(xs[:, e, 1].mean()) > T["steady_floor"] else "straight")
        elif peak[e] > T["periodic"] and rec[e] > T["recurrent"] and elong[e] < T["aligned"]:
            labels.append("circular pattern")
        elif peak[e] > T["periodic"] and elong[e] > T["aligned"]:
            labels.append("aligned pattern")
        else:
            labels.append("irregular")
    return labels, dict(speed=speed, turn_rate=turn, motion_variation=motion_variation, periodicity=peak,
                        period=lag * dt, recurrence=rec, elongation=elong, extent=extent(xy))


def rotation_matrices(quat):
    """(..., 3, 3) rotation matrices of (..., 4) unit quaternions (w, x, y, z); column k is the
    body's k-th axis in the world."""
    w, x, y, z = np.moveaxis(np.asarray(quat, dtype=np.float64), -1, 0)
    return np.stack([np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
                     np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
                     np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1)], -2)


def _bad(msg):
    from .errors import ParamError

    return ParamError(msg)


def mirror_odd(C):
    """C_J = (C21 - C12) / 2 of 2 x 2 matrices C (..., 2, 2): the antisymmetric part of C,
    C - C^T = 2 C_J [[0, -1], [1, 0]]. Under the left-right mirror P (the swap of the two
    channels) C -> P C P exchanges C11 <-> C22 and C12 <-> C21, so C_J -> -C_J: it is the one
    component of C that is odd under the mirror and invariant under rotations of the channel
    plane. C_J > 0 is a counter-clockwise rotation part (C = rho R(alpha) has C_J = rho sin
    alpha, the sign of rotation_angle)."""
    C = np.asarray(C, dtype=float)
    if C.ndim < 2 or C.shape[-2:] != (2, 2):
        raise _bad(f"chirality: C must have shape (..., 2, 2), got {C.shape}")
    return 0.5 * (C[..., 1, 0] - C[..., 0, 1])


def chirality(C):
    """C_J / ||C||_F per sample for C (time, env, 2, 2) or any (..., 2, 2): the mirror-odd share
    of C, with C_J = (C21 - C12) / 2 (mirror_odd; > 0 counter-clockwise) and ||C||_F the
    Frobenius norm of the whole C. It lies in [-1/sqrt 2, 1/sqrt 2]: 0 for a mirror-symmetric C
    (c I, or any C with C12 = C21), sin(alpha) / sqrt 2 for C = rho R(alpha), +-1/sqrt 2 for a pure
    rotation by +-90 degrees. C = 0 gives 0. It changes sign under the mirror and is unchanged by
    a rescaling of C. The squares are summed in mirror pairs, (C11^2 + C22^2) + (C12^2 + C21^2),
    so the mirror image of C gives exactly (bitwise) the negated value."""
    cj = mirror_odd(C)
    C = np.asarray(C, dtype=float)
    norm = np.sqrt((C[..., 0, 0] ** 2 + C[..., 1, 1] ** 2) + (C[..., 0, 1] ** 2 + C[..., 1, 0] ** 2))
    return np.where(norm > 0, cj / np.where(norm > 0, norm, 1.0), 0.0)


def chirality_late(C, late=1.0 / 3.0):
    """chirality(C) averaged over the last `late` of the samples (time axis 0): one value per env
    (the atlas's column; the last third, as the labels are judged)."""
    chi = chirality(C)
    if chi.ndim < 1 or chi.shape[0] < 1:
        raise _bad(f"chirality_late: C must have a time axis, got shape {np.shape(C)}")
    if not 0 < late <= 1:
        raise _bad(f"chirality_late: late must be in (0, 1], got {late}")
    k = min(int(np.floor(chi.shape[0] * (1 - late))), chi.shape[0] - 1)
    return chi[k:].mean(axis=0)


def _slope(t, y):
    """Least-squares slope of y against t."""
    tc = t - t.mean()
    return float((tc * (y - y.mean())).sum() / (tc * tc).sum())


def growth_rate(t, cj, start=None):
    """lambda_J, the exponential growth rate (> 0) or decay rate (< 0) of |C_J(t)| ~ exp(lambda_J t),
    in 1 / (unit of t), from records cj (time, env) (or (time,)) at the times t (time,).

    The fit: least squares of ln|cj| against t over the window t >= t0 + start (t_end - t0), with
    start = GROWTH['start'] = 1/3 (the last two thirds of the record). Returned as a dict:
      per_env     the slope of ln|cj_e(t)| of each env, over the window's samples where cj_e is
                  finite and nonzero (NaN with fewer than GROWTH['min_points'] of them)
      ensemble    the median of per_env over the envs that have one (the robust ensemble value:
                  a few envs that leave the linear regime, or jump to another fixed point of
                  the loop, do not move it)
      mean_curve  the slope of ln|<s_e cj_e(t)>_e|, the sign-aligned ensemble mean (s_e = the sign
                  of cj_e at the first record, the seed's): the mean-field rate, in which a part
                  of C_J that the noise drives with a random sign averages out
      t0, t1      the window; n_envs the number of envs with a per_env value
    Why this window (fixed before any run): the record starts at the seed, a mirror-symmetric
    state plus a tiny C_J. In its first part the loop's fluctuations, the rules' running
    averages (PiMax's Sigma, 1/eps_sigma = 100 calls; DEP's C_upd, 1/urate calls; the learned
    model) and the seed's direction among the mirror-odd modes (C_J, (C11 - C22) / 2, the odd
    part of h and of the model) settle; a third of the record is left to that, two thirds to the
    fit, whose error falls as the window's length to the -1/2. Runs are sized so that these
    transients are much shorter than a third."""
    start = GROWTH["start"] if start is None else float(start)
    if not 0 <= start < 1:
        raise _bad(f"growth_rate: start must be in [0, 1), got {start}")
    t = np.asarray(t, dtype=float)
    y = np.asarray(cj, dtype=float)
    if y.ndim == 1:
        y = y[:, None]
    if t.ndim != 1 or y.ndim != 2 or y.shape[0] != t.shape[0] or len(t) < 2:
        raise _bad(f"growth_rate: t must have shape (time,) and cj (time, env) with the same time axis "
                   f"and at least 2 records, got {t.shape} and {np.shape(cj)}")
    if not np.all(np.diff(t) > 0):
        raise _bad("growth_rate: t must increase strictly")
    t0 = t[0] + start * (t[-1] - t[0])
    w = t >= t0
    E = y.shape[1]
    per = np.full(E, np.nan)
    for e in range(E):
        v = y[w, e]
        ok = np.isfinite(v) & (v != 0)
        if ok.sum() >= GROWTH["min_points"] and np.ptp(t[w][ok]) > 0:
            per[e] = _slope(t[w][ok], np.log(np.abs(v[ok])))
    sign = np.where(y[0] < 0, -1.0, 1.0)
    mean = (y[w] * sign).mean(axis=1)
    ok = np.isfinite(mean) & (mean != 0)
    curve = _slope(t[w][ok], np.log(np.abs(mean[ok]))) if ok.sum() >= GROWTH["min_points"] else np.nan
    have = np.isfinite(per)
    return dict(per_env=per, ensemble=float(np.median(per[have])) if have.any() else np.nan,
                mean_curve=curve, t0=float(t[w][0]), t1=float(t[-1]), n_envs=int(have.sum()))
