"""Each body's default physics step (RUN_DEFAULTS) against a finer one on behaviour-level
quantities (bodies' "Step size" notes; docs/physics.md). The default suite compares with
0.25 ms, the slow suite with the 0.05 ms reference the defaults were chosen against. The
tolerances are physical scales of each behaviour, stated here:
  TWOWHEELED  fixed-SO(2) circle radius 0.5 %; time-mean sinking while driving 0.5 mm, at rest
              1e-6 mm; slow wheel commands (u = -0.05, 0.02, 0.3) tracked within 0.002 at both
  HEXAPOD     trunk height 6 s after the drop 2 mm, six loaded feet, nothing else touching; the
              mean trunk height of three gentle periodic gaits (sine, amplitude 0.3, 0.5 Hz,
              phase steps 0.5, 1, 2 rad) continued from the 0.05 ms run's state 2 s after the
              drop, 1 cm each (their paths are chaotic: the path length spreads by +-15 % between
              0.05 and 1 ms, so it is not compared). The same gaits from the drop are measured
              (gait_height) but not judged since issue 30: the drop is where the gaits part (from
              it, the third gait's mean height differs by 2 cm between 0.025 and 0.05 ms; settled,
              by 0.1 mm); benchmarks/hexapod_step_choice.py reports them
  HUMANOID    hanging height (u = 0) 1 mm; the Braitenberg man (C = -1.2 I, s4avg 15) keeps its
              running mode (autocorrelation > 0.8), period 5 %, amplitude 15 %
"""
import functools

import numpy as np
import pytest

import taichi_so as ts
from taichi_so import bodies
from conftest import periodicity

FINE = 2.5e-4
REFERENCE = 5e-5


def _with_step(body, h, **params):
    dt = params.pop("dt", bodies.get(body).RUN_DEFAULTS.get("dt", 0.01))
    return {**params, "dt": dt, "substeps": int(round(dt / h))}


def _default_step(body):
    d = bodies.get(body).RUN_DEFAULTS
    return d.get("dt", 0.01) / d["substeps"]


def _circle_radius(xy):
    A = np.c_[2 * xy[:, 0], 2 * xy[:, 1], np.ones(len(xy))]
    c, *_ = np.linalg.lstsq(A, (xy ** 2).sum(1), rcond=None)
    return float(np.sqrt(c[2] + c[0] ** 2 + c[1] ** 2))


def twowheeled_metrics(h):
    p = _with_step("twowheeled", h)
    slow = ts.Simulation("twowheeled", envs=3, controller="constant", params={**p, "u": [-0.05, 0.02, 0.3]})
    slow.run(seconds=10, record=())
    rates = slow.snapshot()["qd"][:, 1:] / 12.0
    rest = ts.Simulation("twowheeled", controller="constant", params={**p, "u": 0.0})
    rest.run(seconds=5, record=())
    so2 = ts.Simulation("twowheeled", controller="so2", params=p)
    out = so2.run(seconds=40, record=("base",), record_every=5)
    pos = out["base_pos"][len(out["time"]) // 2:, 0]
    return dict(rates=rates, sink_rest=0.25 - rest.snapshot()["base_pos"][0, 2],
                radius=_circle_radius(pos[:, :2]), sink_driving=0.25 - pos[:, 2].mean())


GAIT = dict(amplitude=0.3, frequency=0.5, phase=[0.5, 1.0, 2.0])


@functools.cache
def _settled_gaits():
    """The gaits' state 2 s after the drop, run at the 0.05 ms reference (computed once)."""
    sim = ts.Simulation("hexapod", envs=3, controller="sine", params=_with_step("hexapod", REFERENCE, **GAIT))
    sim.run(seconds=2, record=())
    return sim.snapshot()


def hexapod_metrics(h):
    drop = ts.Simulation("hexapod", controller="fixed", params=_with_step("hexapod", h, c=0.0, gravity=-6.0))
    drop.run(seconds=6, record=())
    centres, radii = drop.contact_points()
    bottom = centres[0, :, 2] - radii[0]
    m = drop.model
    feet = np.array([m.segment_names[b].startswith("tarsus") for b in np.repeat(np.arange(m.nb), m.contact_count)])
    gait = ts.Simulation("hexapod", envs=3, controller="sine", params=_with_step("hexapod", h, **GAIT))
    out = gait.run(seconds=10, record=("base",), record_every=10)
    gait.restore(_settled_gaits())
    settled = gait.run(seconds=8, record=("base",), record_every=10)
    return dict(stand=drop.snapshot()["base_pos"][0, 2], feet_loaded=int((bottom[feet] < 0).sum()),
                others_clear=float(bottom[~feet].min()), gait_height=out["base_pos"][20:, :, 2].mean(0),
                settled_gait_height=settled["base_pos"][:, :, 2].mean(0))


def humanoid_metrics(h):
    p = _with_step("humanoid", h)
    sim = ts.Simulation("humanoid", envs=2, seed=3, controller="fixed",
                        params={**p, "c": [0.0, -1.2], "noise": [0.0, 0.01], "s4avg": [1, 15]})
    out = sim.run(seconds=40.0, record=("sensors", "base"))
    assert not sim.diverged
    amp, acf, period = periodicity(out["x"][-1000:, 1], p["dt"])
    return dict(hang=out["base_pos"][-250:, 0, 2].mean(), amp=amp, acf=acf, period=period)


def _compare(body, ref_step):
    fn = {"twowheeled": twowheeled_metrics, "hexapod": hexapod_metrics, "humanoid": humanoid_metrics}[body]
    got, ref = fn(_default_step(body)), fn(ref_step)
    if body == "twowheeled":
        for r in (got, ref):
            assert r["rates"][:, 0] == pytest.approx([-0.05, 0.02, 0.3], abs=0.002)
        assert got["radius"] == pytest.approx(ref["radius"], rel=0.005)
        assert got["sink_driving"] == pytest.approx(ref["sink_driving"], abs=5e-4)
        assert got["sink_rest"] == pytest.approx(ref["sink_rest"], abs=1e-9)
    elif body == "hexapod":
        for r in (got, ref):
            assert r["feet_loaded"] == 6 and r["others_clear"] > 0.05
        assert got["stand"] == pytest.approx(ref["stand"], abs=2e-3)
        assert got["settled_gait_height"] == pytest.approx(ref["settled_gait_height"], abs=0.01)
    else:
        assert got["hang"] == pytest.approx(ref["hang"], abs=1e-3)
        assert got["acf"] > 0.8 and ref["acf"] > 0.8
        assert got["period"] == pytest.approx(ref["period"], rel=0.05)
        assert got["amp"] == pytest.approx(ref["amp"], rel=0.15)
    return got, ref


@pytest.mark.parametrize("body", ["twowheeled", "hexapod", "humanoid"])
def test_default_step_agrees_with_a_fine_step(body):
    _compare(body, FINE)


@pytest.mark.slow
@pytest.mark.parametrize("body", ["twowheeled", "hexapod", "humanoid"])
def test_default_step_agrees_with_the_reference_step(body):
    _compare(body, REFERENCE)


@pytest.mark.parametrize("name", bodies.names())
def test_every_registered_body_hands_its_run_defaults_to_the_simulation(name):
    """The run defaults a body module declares reach Simulation (the humanoid variants are objects
    of bodies.humanoid.BODIES, which once carried none: they ran at dt 0.01 x 10)."""
    from importlib import import_module

    from taichi_so.simulation import run_defaults

    declared = getattr(import_module(f"taichi_so.bodies.{bodies._MODULES[name]}"), "RUN_DEFAULTS", {})
    assert run_defaults(bodies.get(name)) == declared
