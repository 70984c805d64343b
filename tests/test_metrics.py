"""The behaviour metrics on synthetic paths whose answer is known."""
import numpy as np

from taichi_so import metrics

DT = 0.2


def signals(xy):
    """Speed and yaw rate of a path (time, env, 2) by finite differences (heading = velocity)."""
    v = np.gradient(xy, DT, axis=0)
    heading = np.unwrap(np.arctan2(v[..., 1], v[..., 0]), axis=0)
    return np.stack([np.linalg.norm(v, axis=-1), np.gradient(heading, DT, axis=0)], axis=-1)


def paths(T=1200.0):
    t = np.arange(0, T, DT)
    rng = np.random.default_rng(3)
    circle = np.stack([5 * np.cos(0.2 * t), 5 * np.sin(0.2 * t)], -1)
    line = np.stack([0.5 * t, 0 * t], -1)
    epicycle = circle * 4 + np.stack([1.5 * np.cos(1.3 * t), 1.5 * np.sin(1.3 * t)], -1)
    wiggle = np.stack([0.3 * t, 2.0 * np.sin(0.8 * t)], -1)
    walk = np.cumsum(rng.normal(size=(len(t), 2)) * 0.3, axis=0)
    rest = np.zeros((len(t), 2)) + 1.0
    return np.stack([circle, line, epicycle, wiggle, walk, rest, circle], axis=1)


def test_classify_known_paths():
    xy = paths()
    sig = signals(xy)
    # the last path is the circle again, with white fluctuations of its speed and yaw rate of 20%
    sig[:, -1] *= 1 + 0.2 * np.random.default_rng(4).normal(size=sig[:, -1].shape)
    labels, m = metrics.classify(xy, sig, DT)
    assert labels == ["circle", "straight", "circular pattern", "aligned pattern", "irregular", "rest", "circle"], (labels, m)
    # the line only "recurs" where the second half starts within the tolerance of the first
    assert m["recurrence"][0] > 0.95 and m["recurrence"][1] < 0.1
    assert abs(m["period"][2] - 2 * np.pi / (1.3 - 0.2)) < 0.5   # the loop period seen from the robot


def test_recurrence_counts_only_the_earlier_path():
    t = np.arange(0, 100, 0.1)
    out_and_back = np.concatenate([t, t[::-1]])[:, None] * np.array([1.0, 0.0])
    away = np.concatenate([t, t + 100])[:, None] * np.array([1.0, 0.0])
    r = metrics.recurrence(np.stack([out_and_back, away], axis=1), tol=0.5)
    assert r[0] == 1.0 and r[1] < 0.01


def test_periodicity_and_elongation():
    t = np.arange(0, 200, 0.1)
    x = np.stack([np.sin(2 * np.pi * t / 7.0), np.random.default_rng(0).normal(size=len(t))], axis=1)[..., None]
    peak, lag = metrics.periodicity(x, 5, 300)
    assert peak[0] > 0.95 and abs(lag[0] * 0.1 - 7.0) < 0.15 and peak[1] < 0.2
    ell = np.stack([np.stack([10 * np.cos(t), np.sin(t)], -1), np.stack([np.cos(t), np.sin(t)], -1)], axis=1)
    e = metrics.elongation(ell)
    assert abs(e[0] - 10) < 0.1 and abs(e[1] - 1) < 0.01


def test_so2_index_and_angle():
    a = 0.3
    R = 1.7 * np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    S = np.array([[1.0, 0.5], [0.5, 1.0]])
    C = np.stack([R, S, 1.2 * np.eye(2)])[None]
    idx = metrics.so2_index(C)
    assert idx[0] < 1e-12 and idx[2] < 1e-12 and idx[1] > 0.5
    assert np.allclose(metrics.rotation_angle(C)[0], [a, 0.0, 0.0])


def test_rotation_matrices_match_the_reference_and_are_rotations():
    import numpy as np

    from reference_dynamics import quat_to_rot
    from taichi_so.metrics import rotation_matrices

    q = np.random.default_rng(0).normal(size=(5, 3, 4))
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    R = rotation_matrices(q)
    assert R.shape == (5, 3, 3, 3)
    assert np.allclose(R[2, 1], quat_to_rot(q[2, 1]), atol=1e-15)
    assert np.allclose(np.einsum("...ji,...jk->...ik", R, R), np.eye(3), atol=1e-12)
