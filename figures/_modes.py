"""Whole-body motion patterns of the HUMANOID and HEXAPOD figure scripts: how periodic a run's
sensor signals are, the phase between two joints, and the paper's running motion pattern (RMP)
as a test with fixed thresholds.

Definitions (per env, over an analysis window of sensor values x, shape (time, env, sensors),
sampled every dt seconds):
  amplitude    the largest standard deviation of any sensor
  periodicity  for each of the ACTIVE most varying sensors its normalised autocorrelation r(k);
               its peak is the largest r after the first zero crossing and its lag the period;
               the median over those sensors of peak (acf) and of lag (period [s])
  phase(a, b)  the angle [deg] of b's Fourier component at the period relative to a's
               (+-180: anti-phase, 0: in phase)
The RMP thresholds (RUNNING) are those of tests/test_humanoid.py's Braitenberg-man test, which
were fixed before any figure run; REST is its fixed-point bound.
"""
from __future__ import annotations

import numpy as np

ACTIVE = 6
RUNNING = dict(amplitude=0.3, acf=0.8, period=(0.5, 2.0), anti_phase_deg=150.0)
REST = 0.05         # amplitude below this: a fixed point (plus the bungee's bob)
# The running pattern's phase relations (Sect. 3): left and right legs, knees and arms in
# anti-phase, each arm in anti-phase with the leg of its side.
RUNNING_PAIRS = (("hip_l_a1", "hip_r_a1"), ("knee_l", "knee_r"), ("shoulder_l_a2", "shoulder_r_a2"),
                 ("hip_l_a1", "shoulder_l_a2"))


def _acf_peak(s):
    s = s - s.mean()
    n = len(s)
    size = 1 << int(np.ceil(np.log2(2 * n)))
    f = np.fft.rfft(s, n=size)
    r = np.fft.irfft(f * np.conj(f), n=size)[: n // 2]
    r = r / (r[0] + 1e-300)
    k0 = int(np.argmax(r < 0))
    if k0 == 0:
        return 0.0, 0
    k = k0 + int(np.argmax(r[k0:]))
    return float(r[k]), k


def periodicity(x, dt):
    """(amplitude, acf, period) per env (arrays), as defined in the module docstring."""
    x = np.asarray(x, dtype=float)
    E = x.shape[1]
    amp, acf, period = np.zeros(E), np.zeros(E), np.zeros(E)
    for e in range(E):
        std = x[:, e].std(0)
        amp[e] = std.max()
        peaks = [_acf_peak(x[:, e, i]) for i in np.argsort(-std)[:ACTIVE]]
        acf[e] = np.median([p[0] for p in peaks])
        period[e] = np.median([p[1] for p in peaks]) * dt
    return amp, acf, period


def phase(a, b, period, dt):
    """Phase [deg] of signal b relative to a at the given period (per env: a, b are (time, env))."""
    t = np.arange(a.shape[0])[:, None] * dt
    z = np.exp(-2j * np.pi * t / np.where(period > 0, period, np.inf)[None, :])
    pa = ((a - a.mean(0)) * z).sum(0)
    pb = ((b - b.mean(0)) * z).sum(0)
    return np.degrees(np.angle(pb / (pa + 1e-300)))


def running_pattern(x, dt, names):
    """Per env: the periodicity numbers, the phases of RUNNING_PAIRS and whether the window shows
    the running motion pattern (every RUNNING threshold met) or rest (amplitude < REST)."""
    amp, acf, period = periodicity(x, dt)
    phases = {f"{a}/{b}": phase(x[:, :, names.index(a)], x[:, :, names.index(b)], period, dt)
              for a, b in RUNNING_PAIRS}
    lo, hi = RUNNING["period"]
    runs = (amp > RUNNING["amplitude"]) & (acf > RUNNING["acf"]) & (period > lo) & (period < hi)
    for p in phases.values():
        runs &= np.abs(p) > RUNNING["anti_phase_deg"]
    return dict(amplitude=amp, acf=acf, period=period, phases=phases, running=runs, rest=amp < REST)


def verdict(holds, of, majority=0.5):
    """'reproduces' when the claim holds in more than `majority` of the seeds."""
    return "reproduces" if holds > majority * of else "does not reproduce"
