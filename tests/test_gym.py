"""The Gymnasium vector environment: spaces, deterministic reset and step (bit for bit), a random
policy for 1000 steps with next-step autoreset, truncation and termination, an in-kernel
learning controller added to the action, Gymnasium's own env checker on the one-env variant; the
Gymnasium ids (gymnasium.make of one, make_vec through the vector entry point) and an MJCF model
through make_vec."""
import sys

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium", reason="Gymnasium is an optional extra: pip install 'taichi-so[gym]'")

import taichi_so as ts  # noqa: E402
from taichi_so import gym as tsgym  # noqa: E402
from taichi_so.errors import ParamError  # noqa: E402

NOISE = {"noise": 0.05, "noise_seconds": 1.0}


@pytest.fixture(scope="module")
def env():
    e = tsgym.make_vec("twowheeled", 4, max_episode_steps=300, **NOISE)
    yield e
    e.close()


def test_spaces_and_autoreset_mode(env):
    assert env.metadata["autoreset_mode"] == gym.vector.AutoresetMode.NEXT_STEP
    assert env.single_observation_space.shape == (2,) and env.single_action_space.shape == (2,)
    assert env.observation_space.shape == (4, 2) and env.action_space.shape == (4, 2)
    obs, info = env.reset(seed=3)
    assert obs in env.observation_space and obs.dtype == np.float64 and info == {}


def _rollout(env, seed, steps, policy_seed=0):
    rng = np.random.default_rng(policy_seed)
    obs, _ = env.reset(seed=seed)
    out = [obs.copy()]
    for _ in range(steps):
        obs, rew, term, trunc, _ = env.step(rng.uniform(-1, 1, env.action_space.shape))
        out.append(np.concatenate([obs.ravel(), rew, term, trunc]))
    return out


def test_reset_and_step_are_deterministic(env):
    a, b = _rollout(env, 5, 40), _rollout(env, 5, 40)
    assert all(np.array_equal(x, y) for x, y in zip(a, b))
    c = _rollout(env, 6, 40)
    assert not np.array_equal(a[0], c[0])                   # another seed, other sensor noise


def test_observation_is_what_the_next_control_step_senses(env):
    """obs after step k equals the sensors the kernel reads at the start of step k+1 (recorded x)."""
    sim = env.sim
    env.reset(seed=2)
    obs, *_ = env.step(np.full((4, 2), 0.5))
    sim.set_action(np.full((4, 2), 0.5))
    x_next = sim.run(steps=1, record=("sensors",))["x"][0]
    assert np.array_equal(obs, x_next)


def test_random_policy_1000_steps_with_truncation_and_autoreset(env):
    rng = np.random.default_rng(1)
    env.reset(seed=1)
    truncs, resets, speed = 0, 0, 0.0
    for k in range(1000):
        obs, rew, term, trunc, _ = env.step(rng.uniform(-1, 1, (4, 2)))
        assert obs.shape == (4, 2) and np.all(np.isfinite(obs)) and not term.any()
        if k and prev_done.any():                               # noqa: F821 (set below)
            assert np.all(rew[prev_done] == 0.0) and not trunc[prev_done].any()
            resets += int(prev_done.sum())
        truncs += int(trunc.sum())
        prev_done = term | trunc                                # noqa: F841
        speed = max(speed, float(np.abs(obs).max()))
    assert truncs == 3 * 4 and resets == 3 * 4                 # episodes of 300 steps: 3 ends, 3 resets
    assert speed > 0.01                                         # the wheels did turn


def test_terminated_on_divergence(env):
    env.reset(seed=0)
    snap = env.sim.snapshot()
    snap["qd"][1, 1] = np.nan                                   # env 1's state stops being finite
    env.sim.restore(snap)
    _, _, term, trunc, _ = env.step(np.zeros((4, 2)))
    assert list(term) == [False, True, False, False] and not trunc.any()
    obs, rew, term, _, _ = env.step(np.zeros((4, 2)))           # next step: env 1 starts again
    assert np.all(np.isfinite(obs)) and not term.any() and rew[1] == 0.0


def test_inner_learning_controller_adds_to_the_action(taichi):
    e = tsgym.make_vec("twowheeled", 2, controller="so2", max_episode_steps=100)
    e.reset(seed=0)
    obs0 = e.sim.observe()[0].copy()
    for _ in range(20):
        e.step(np.zeros((2, 2)))
    moved = e.sim.snapshot()["qd"]
    assert np.abs(moved).max() > 0.1 and obs0.shape == (2, 2)  # the SO(2) controller drives alone


def test_gymnasium_env_checker_on_one_env(taichi):
    from gymnasium.utils.env_checker import check_env

    single = tsgym.make("twowheeled", max_episode_steps=50, **NOISE)
    check_env(single, skip_render_check=True)
    obs, _ = single.reset(seed=4)
    assert obs in single.observation_space


def test_bad_actions_and_missing_gymnasium_are_one_line(env, monkeypatch):
    env.reset(seed=0)
    with pytest.raises(ParamError, match="actions: expected finite numbers of shape"):
        env.step(np.zeros((3, 2)))
    monkeypatch.setitem(sys.modules, "gymnasium", None)
    with pytest.raises(ParamError, match=r"pip install 'taichi-so\[gym\]'"):
        tsgym.make_vec("twowheeled", 1)
    assert ts is not None


def test_an_external_controller_with_an_inner_rule_saves_and_loads(taichi, tmp_path):
    """Simulation.load rebuilds the inner controller too (it once came back without one)."""
    from taichi_so.controllers import External

    sim = ts.Simulation("twowheeled", envs=2, controller=External(inner="so2"))
    sim.run(steps=50, record=())
    sim.save(tmp_path / "x.npz")
    back = ts.Simulation.load(tmp_path / "x.npz")
    assert back.controller.name == "external" and back.controller.inner.name == "so2"
    a, b = sim.run(steps=50, record=("base",)), back.run(steps=50, record=("base",))
    assert np.abs(a["base_pos"][-1] - a["base_pos"][0]).max() > 1e-3          # it moved
    assert np.array_equal(a["base_pos"], b["base_pos"])


def test_gymnasium_ids_are_registered_for_the_built_in_bodies():
    from importlib.metadata import entry_points

    assert {"taichi_so/Twowheeled-v0", "taichi_so/Hexapod-v0", "taichi_so/Humanoid-v0"} <= set(tsgym.GYM_IDS)
    for env_id, body in tsgym.GYM_IDS.items():
        spec = gym.spec(env_id)
        assert body in ts.body_names() and spec.kwargs == {"body": body} and spec.max_episode_steps == 1000
        assert spec.vector_entry_point == "taichi_so.gym:make_vec"
    (ep,) = [e for e in entry_points(group="gymnasium.envs") if e.name == "taichi_so"]
    assert ep.load() is tsgym.register_envs                 # the declared plugin entry point


def test_gymnasium_make_of_an_id_is_one_env(taichi):
    single = gym.make("taichi_so/Twowheeled-v0", max_episode_steps=3, **NOISE)
    assert isinstance(single, gym.Env) and not isinstance(single.unwrapped, gym.vector.VectorEnv)
    obs, _ = single.reset(seed=4)
    assert obs.shape == (2,) and obs in single.observation_space
    for k in range(3):
        obs, rew, term, trunc, _ = single.step(single.action_space.sample())
        assert obs in single.observation_space and isinstance(rew, float) and not term and trunc == (k == 2)
    single.close()


def test_gymnasium_make_vec_of_an_id_is_our_vector_env(env):
    vec = gym.make_vec("taichi_so/Twowheeled-v0", num_envs=4, vectorization_mode="vector_entry_point",
                       max_episode_steps=300, **NOISE)
    assert type(vec).__name__ == "TaichiSOVectorEnv" and vec.num_envs == 4 and vec.max_episode_steps == 300
    a, b = _rollout(vec, 5, 3), _rollout(env, 5, 3)         # the same env as make_vec's, bit for bit
    assert all(np.array_equal(x, y) for x, y in zip(a, b))
    vec.close()


ARM = """<mujoco model="arm">
  <worldbody>
    <body name="upper" pos="0 0 1">
      <joint name="shoulder" axis="0 1 0" range="-90 90"/>
      <geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.03" mass="0.4"/>
      <body name="lower" pos="0.3 0 0">
        <joint name="elbow" axis="0 1 0"/>
        <geom type="capsule" fromto="0 0 0 0.25 0 0" size="0.025" mass="0.2"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor joint="shoulder" gear="2" ctrlrange="-1 1"/>
    <motor joint="elbow" ctrlrange="-1 1"/>
  </actuator>
</mujoco>
"""


def test_an_mjcf_model_through_make_vec(taichi, tmp_path):
    pytest.importorskip("mujoco")
    path = tmp_path / "arm.xml"
    path.write_text(ARM)
    vec = tsgym.make_vec(body=str(path), num_envs=2, max_episode_steps=3)
    assert vec.single_observation_space.shape == (2,) and vec.single_action_space.shape == (2,)
    obs, _ = vec.reset(seed=0)
    for k in range(3):
        obs, rew, term, trunc, _ = vec.step(np.ones((2, 2)))
        assert np.all(np.isfinite(obs)) and not term.any() and trunc.all() == (k == 2)
    assert np.all(obs[:, 1] > 0.01)                           # the elbow turned under its motor
    vec.close()
