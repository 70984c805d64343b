"""Shared helpers. One ti.init per test process (taichi_so.init runs on first use)."""
import hashlib

import numpy as np
import pytest

import taichi_so as ts

PHYSICS_KEYS = ("base_pos", "base_quat", "base_vel", "q", "qd", "servo_i", "noise_m", "step")


def state_hash(snap, env=None):
    h = hashlib.sha256()
    for k in sorted(snap):
        a = np.ascontiguousarray(snap[k])
        if env is not None and a.ndim >= 1:
            a = np.ascontiguousarray(a[env])
        h.update(k.encode())
        h.update(a.tobytes())
    return h.hexdigest()


def env_slice(snap, e):
    return {k: v[e:e + 1] if np.ndim(v) >= 1 else v for k, v in snap.items()}


def mirror_defect(a, b, keys=None):
    """Largest |a - b| over the state arrays (0.0 means bitwise equal up to the sign of zero)."""
    keys = keys or [k for k in a if k not in ("time_step", "seed")]
    return max(float(np.max(np.abs(np.asarray(a[k], float) - np.asarray(b[k], float)), initial=0.0)) for k in keys)


@pytest.fixture(scope="session")
def taichi():
    return ts.init()


def periodicity(x, dt):
    """Largest sensor std of x (T x n); the median autocorrelation peak of the 6 most active
    sensors and the median lag of those peaks [s]."""
    amp = x.std(0)
    peaks = []
    for i in np.argsort(-amp)[:6]:
        s = x[:, i] - x[:, i].mean()
        r = np.array([np.dot(s[:len(s) - k], s[k:]) for k in range(len(s) // 2)]) / np.dot(s, s)
        k0 = np.argmax(r < 0)
        k = k0 + int(np.argmax(r[k0:]))
        peaks.append((r[k], k * dt))
    return float(amp.max()), float(np.median([p[0] for p in peaks])), float(np.median([p[1] for p in peaks]))
