"""Bad input gets one clear error naming the field and what is allowed; a diverging env is
reported with env and step, frozen, and costs nothing already recorded."""
import numpy as np
import pytest

import taichi_so as ts
from taichi_so.params import Param


def test_unknown_parameter_names_it_and_lists_allowed():
    with pytest.raises(ts.ParamError, match=r"unknown parameter 'wheel_sise'.*wheel_size"):
        ts.Simulation("twowheeled", params={"wheel_sise": 1.1})


def test_out_of_range_parameter():
    with pytest.raises(ts.ParamError, match=r"'mass_factor' = -1 is out of range; allowed: a number in \[0.01, 100\]"):
        ts.Simulation("twowheeled", params={"mass_factor": -1.0})


def test_wrong_array_length():
    with pytest.raises(ts.ParamError, match=r"'wheel_size' has shape \(3,\).*\(4,\)"):
        ts.Simulation("twowheeled", envs=4, params={"wheel_size": [1.0, 1.1, 1.2]})


def test_shared_parameter_must_be_equal_in_all_envs():
    with pytest.raises(ts.ParamError, match="'substeps' must have one value for all envs"):
        ts.Simulation("twowheeled", envs=2, params={"substeps": [5, 10]})


def test_unknown_body_and_controller():
    with pytest.raises(ts.ParamError, match=r"unknown body 'twowheel'; allowed: .*twowheeled"):
        ts.Simulation("twowheel")
    with pytest.raises(ts.ParamError, match=r"unknown controller 'ulrr'"):
        ts.Simulation("twowheeled", controller="ulrr")


class BadBody:
    NAME = "bad"
    PARAMS = {"m": Param(1.0)}

    @staticmethod
    def build(p, b):
        b.base("trunk", mass=p["m"], inertia=np.eye(3))


class UnorderedBody:
    NAME = "unordered"
    PARAMS = {}

    @staticmethod
    def build(p, b):
        b.base("trunk", mass=1.0, inertia=np.eye(3))
        b.link("a", "trunk", mass=1.0, inertia=np.eye(3))
        b.link("a2", "a", mass=1.0, inertia=np.eye(3))
        b.link("b", "trunk", mass=1.0, inertia=np.eye(3))


def test_malformed_body_descriptions():
    with pytest.raises(ts.BodyError, match=r"body 'bad'.*segment 'trunk': mass must be > 0.*got -2"):
        ts.Simulation(BadBody, params={"m": -2.0})
    with pytest.raises(ts.BodyError, match=r"breadth-first order.*'b'"):
        ts.Simulation(UnorderedBody)
    with pytest.raises(ts.ParamError, match=r"a body object needs NAME, PARAMS and build"):
        ts.Simulation(object())


def test_bad_run_arguments():
    sim = ts.Simulation("twowheeled")
    with pytest.raises(ts.ParamError, match="exactly one of steps= or seconds="):
        sim.run()
    with pytest.raises(ts.ParamError, match="unknown record group 'pose'"):
        sim.run(steps=1, record=("pose",))
    with pytest.raises(ts.ParamError, match="record_every must be a positive integer"):
        sim.run(steps=1, record_every=0)


def test_bad_snapshot_file(tmp_path):
    p = tmp_path / "x.npz"
    np.savez(p, config=np.array("{}"))
    with pytest.raises(ts.SnapshotError, match="x.npz: unknown controller"):
        ts.Simulation.load(p)
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    with pytest.raises(ts.SnapshotError, match="junk.npz: not a taichi-so snapshot"):
        ts.Simulation.load(tmp_path / "junk.npz")
    sim = ts.Simulation("twowheeled")
    snap = sim.snapshot()
    snap["q"] = snap["q"][:, :1]
    with pytest.raises(ts.SnapshotError, match=r"field 'q' has shape \(1, 1\)"):
        sim.restore(snap)
    old = {k: v for k, v in sim.snapshot().items() if k != "a"}      # written before `a` was state
    with pytest.raises(ts.SnapshotError, match="missing field 'a' \\(the body accelerations"):
        sim.restore(old)


def test_diverging_env_is_frozen_and_reported_while_others_go_on():
    # env 1: a 1 g ball on a rope of 1e9 N/m at h = 1 ms (h^2 k / m = 1e6), with the rope's law
    # explicit (contact_implicit 0): the spring explodes (implicit, it would not)
    params = {"mass": [1.0, 0.001], "rope_k": [0.0, 1e9], "height": [0.05, 2.5], "contact_implicit": [1.0, 0.0]}
    sim = ts.Simulation("sphere", envs=2, controller="constant", params=params)
    with pytest.warns(RuntimeWarning, match=r"env 1 diverged \(non-finite state or motor output\) at control step \d+"):
        out = sim.run(steps=300, record=("base",))
    assert list(sim.diverged) == [1]
    step = sim.diverged[1]
    assert 0 < step < 300
    assert np.all(np.isfinite(out["base_pos"][:, 0]))
    assert np.all(np.isfinite(out["base_pos"][: step - 1, 1]))
    ref = ts.Simulation("sphere", envs=2, controller="constant",
                        params={**params, "mass": [1.0, 1.0], "rope_k": [0.0, 0.0]})
    ref.run(steps=300, record=())
    a, b = sim.snapshot(), ref.snapshot()
    assert np.array_equal(a["base_pos"][0], b["base_pos"][0])
    more = sim.run(steps=10, record=("base",))     # runs on; the frozen env stays frozen
    assert np.all(np.isfinite(more["base_pos"][:, 0]))
    assert sim.snapshot()["step"][1] == step


def test_diverging_controller_is_reported_even_when_the_motors_clip_it():
    # env 1's C holds a NaN: y = tanh(nan) while the motor's clipping would keep the physics finite
    C = np.zeros((2, 2, 2))
    C[1, 0, 0] = np.nan
    sim = ts.Simulation("twowheeled", envs=2, controller=ts.controllers.Linear(C=C))
    with pytest.warns(RuntimeWarning, match=r"env 1 diverged \(non-finite state or motor output\) at control step 1 "):
        sim.run(steps=5, record=())
    assert list(sim.diverged) == [1]
