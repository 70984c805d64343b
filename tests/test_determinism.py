"""Bit-exact determinism: across runs, batch sizes, thread counts, launch splits and restores."""
import os
import subprocess
import sys

import numpy as np

import taichi_so as ts
from conftest import env_slice, state_hash

NOISY = {"noise": 0.1, "noise_tau": 0.3, "wheel_size": 1.1}


def test_same_seed_gives_identical_state_bytes():
    a = ts.Simulation("twowheeled", envs=2, seed=7, controller="so2", params=NOISY)
    b = ts.Simulation("twowheeled", envs=2, seed=7, controller="so2", params=NOISY)
    a.run(steps=300, record=())
    b.run(steps=300, record=())
    assert state_hash(a.snapshot()) == state_hash(b.snapshot())
    c = ts.Simulation("twowheeled", envs=2, seed=8, controller="so2", params=NOISY)
    c.run(steps=300, record=())
    assert state_hash(c.snapshot()) != state_hash(a.snapshot())


def test_env_k_identical_in_batch_of_1_and_65():
    """Env k alone and in a batch of 65: two compiled capacities (64 and 128 envs,
    taichi_so/simulation.py capacity) and two env-to-thread maps."""
    E, k = 65, 37
    sizes = np.linspace(1.0, 1.2, E)
    big = ts.Simulation("twowheeled", envs=E, seed=3, controller="so2", params={**NOISY, "wheel_size": sizes})
    one = ts.Simulation("twowheeled", envs=1, seed=ts.env_seeds(3, E)[k:k + 1], controller="so2",
                        params={**NOISY, "wheel_size": sizes[k]})
    rb = big.run(steps=400, record_every=7)
    ro = one.run(steps=400, record_every=7)
    assert state_hash(env_slice(big.snapshot(), k)) == state_hash(one.snapshot())
    assert np.array_equal(rb["base_pos"][:, k], ro["base_pos"][:, 0])


RUNS = """
import hashlib, numpy as np, taichi_so as ts
def runs_hash():
    h = hashlib.sha256()
    for controller in ("so2", "ulr", "homeokinesis", "pimax", "dep"):   # physics alone and with each learning rule
        sim = ts.Simulation("twowheeled", envs=64, seed=5, controller=controller,
                            params={"noise": 0.1, "wheel_size": np.linspace(1.0, 1.2, 64)})
        sim.run(steps=300, record=())
        s = sim.snapshot()
        h.update(b"".join(np.ascontiguousarray(s[k]).tobytes() for k in sorted(s)))
    return h.hexdigest()
"""


def test_one_and_two_threads_identical(tmp_path):
    """The same runs in this process and in a subprocess with another thread count (1, or 2 where
    this process has 1) give the same bytes. The in-process batches (64 envs) share their
    compiled shapes with the other determinism tests."""
    scope = {}
    exec(RUNS, scope)
    here, threads = scope["runs_hash"](), ts.info()["threads"]
    other = 1 if threads != 1 else 2
    script = tmp_path / "run.py"
    script.write_text(RUNS + "print('HASH', runs_hash(), ts.info()['threads'])\n")
    env = dict(os.environ, TAICHI_SO_THREADS=str(other))
    out = subprocess.run([sys.executable, str(script)], env=env, capture_output=True, text=True, timeout=900)
    assert out.returncode == 0, out.stderr
    _, h, used = [ln for ln in out.stdout.splitlines() if ln.startswith("HASH")][0].split()
    assert int(used) == other != threads
    assert h == here


def test_one_launch_equals_many_launches():
    a = ts.Simulation("twowheeled", envs=2, seed=1, controller="so2", params=NOISY)
    b = ts.Simulation("twowheeled", envs=2, seed=1, controller="so2", params=NOISY)
    ra = a.run(steps=120, record_every=4)
    rb = [b.run(steps=1, record_every=4) for _ in range(120)]
    assert state_hash(a.snapshot()) == state_hash(b.snapshot())
    pos_b = np.concatenate([r["base_pos"] for r in rb])
    assert np.array_equal(ra["base_pos"], pos_b)
    assert np.array_equal(ra["time"], np.concatenate([r["time"] for r in rb]))


def test_snapshot_restore_run_equals_uninterrupted(tmp_path):
    a = ts.Simulation("twowheeled", envs=2, seed=2, controller="so2", params=NOISY)
    a.run(steps=150, record=())
    snap = a.snapshot()
    a.save(tmp_path / "mid.npz")
    full = a.run(steps=150)
    a.restore(snap)
    again = a.run(steps=150)
    b = ts.Simulation.load(tmp_path / "mid.npz")
    loaded = b.run(steps=150)
    for k in ("base_pos", "x", "y", "C"):
        assert np.array_equal(full[k], again[k])
        assert np.array_equal(full[k], loaded[k])
    assert state_hash(a.snapshot()) == state_hash(b.snapshot())


def test_padding_envs_of_the_compiled_capacity_are_never_run():
    """A batch of 3 envs runs in fields compiled for 64 (one compile serves 1 to 64 envs); the
    61 padding envs are never stepped, and nothing of them reaches the user."""
    from taichi_so.simulation import capacity

    sim = ts.Simulation("twowheeled", envs=3, seed=4, controller="so2", params=NOISY)
    out = sim.run(steps=10, record_every=5)
    steps = sim.fields.state.step.to_numpy()
    assert capacity(3) == 64 and capacity(64) == 64 and capacity(65) == 128
    assert steps.shape == (64,) and np.all(steps[:3] == 10) and np.all(steps[3:] == 0)
    assert out["base_pos"].shape == (2, 3, 3) and sim.snapshot()["q"].shape[0] == 3
