"""Gymnasium interface: a batched Simulation as a `gymnasium.vector.VectorEnv` (and, for
Gymnasium's own env checker and single-env code, a one-env `gymnasium.Env`).

Observations are the sensors x (what the next control step will read, its noise included),
actions the motor commands in [-1, 1], one control step per `step`. With `controller` set (a
learning rule, e.g. "dep"), that controller runs inside the kernel and its motor output is added
to the action (clipped to [-1, 1]): self-organized exploration under a policy, as depRL uses DEP.
The reward is the body's reward channel (e.g. the hexapod's forward speed), or
`reward(obs, sim)` of the user's choosing; 0 for a body without one.
`terminated` when an env diverges (its state stops being finite), `truncated` at
`max_episode_steps`. Autoreset follows Gymnasium 1.x's next-step mode: the step after an
episode ends resets that env (its action is ignored, reward 0). `reset(seed=s)` gives every env
the seeds `env_seeds(s, num_envs)`; the same seed gives the same observations bit for bit, and
an env's k-th episode after a reset has its own seed derived from that env's.

Gymnasium ids: `import taichi_so.gym` registers `taichi_so/<Body>-v0` for each built-in body
(`GYM_IDS`: taichi_so/Twowheeled-v0, taichi_so/Hexapod-v0, taichi_so/Humanoid-v0, ...), so that
`gymnasium.make("taichi_so/Hexapod-v0")` gives the one-env Env (truncated by Gymnasium's
TimeLimit at the spec's 1000 steps or make's `max_episode_steps`) and
`gymnasium.make_vec(id, num_envs, vectorization_mode="vector_entry_point")` (the default mode
for these ids) gives the batched VectorEnv of `make_vec`; keyword arguments go to `make` and
`make_vec` (controller, seed, body/run parameters). Without the import, name the module in the
id: `gymnasium.make("taichi_so.gym:taichi_so/Hexapod-v0")`. `register_envs` is also declared
under the "gymnasium.envs" entry-point group, for plugin loaders that read it (Gymnasium 1.x
has none). An MJCF model needs no id: `make_vec("path/to/model.xml", num_envs)`.

Gymnasium is an optional extra: `pip install "taichi-so[gym]"`.
"""
from __future__ import annotations

import numpy as np

from .errors import ParamError


def _gymnasium():
    try:
        import gymnasium
    except ImportError:
        raise ParamError("gym: the Gymnasium interface needs the gymnasium package: "
                         "pip install 'taichi-so[gym]'") from None
    return gymnasium


def _episode_seed(seed, episode):
    """The seed of an env's episode `episode` (0: its own seed)."""
    from .kernels.rng import pcg_np
    if episode == 0:
        return np.uint32(seed)
    return pcg_np(np.uint32(seed) ^ pcg_np(np.uint32(episode) + np.uint32(0x9E3779B9)))


def make_vec(body, num_envs=1, controller=None, max_episode_steps=1000, reward=None, seed=0, **params):
    """A gymnasium.vector.VectorEnv of `num_envs` robots of `body` (params as for Simulation)."""
    gym = _gymnasium()
    from .controllers import External
    from .simulation import Simulation

    class TaichiSOVectorEnv(gym.vector.VectorEnv):
        metadata = {"autoreset_mode": gym.vector.AutoresetMode.NEXT_STEP, "render_modes": []}

        def __init__(self):
            if not isinstance(max_episode_steps, (int, np.integer)) or max_episode_steps < 1:
                raise ParamError(f"max_episode_steps: must be a positive integer, got {max_episode_steps!r}")
            self.sim = Simulation(body, envs=int(num_envs), seed=seed, controller=External(controller),
                                  params=params)
            self.num_envs = self.sim.envs
            ns, nm = self.sim.model.ns, self.sim.model.nm
            if nm == 0:
                raise ParamError(f"body: '{self.sim.body.NAME}' has no motors to act on")
            self.single_observation_space = gym.spaces.Box(-np.inf, np.inf, (ns,), np.float64)
            self.single_action_space = gym.spaces.Box(-1.0, 1.0, (nm,), np.float64)
            self.observation_space = gym.vector.utils.batch_space(self.single_observation_space, self.num_envs)
            self.action_space = gym.vector.utils.batch_space(self.single_action_space, self.num_envs)
            self.max_episode_steps = int(max_episode_steps)
            self._reward = reward
            self._initial = None

        def reset(self, *, seed=None, options=None):
            super().reset(seed=seed)
            sim = self.sim
            sim.reset(seed=seed)
            self._initial = sim.snapshot()
            self._episode = np.zeros(self.num_envs, np.int64)
            self._steps = np.zeros(self.num_envs, np.int64)
            self._done = np.zeros(self.num_envs, bool)
            obs, _ = sim.observe()
            return obs, {}

        def step(self, actions):
            if self._initial is None:
                raise ParamError("step: call reset() first")
            sim = self.sim
            a = np.asarray(actions, dtype=np.float64)
            if a.shape != self.action_space.shape or not np.all(np.isfinite(a)):
                raise ParamError(f"actions: expected finite numbers of shape {self.action_space.shape}, got "
                                 f"shape {a.shape}")
            sim.set_action(np.clip(a, -1.0, 1.0))
            sim.run(steps=1, record=())
            again = self._done
            if again.any():
                self._restart(np.flatnonzero(again))
            obs, r = sim.observe()
            if self._reward is not None:
                rew = np.asarray(self._reward(obs, sim), dtype=np.float64)
            else:                              # the body's reward channel (0 where it has none)
                rew = r.copy() if sim.model.reward_kind >= 0 else np.zeros(self.num_envs)
            self._steps = np.where(again, 0, self._steps + 1)
            term = np.zeros(self.num_envs, bool)
            for e in sim.diverged:
                term[e] = not again[e]
            trunc = ~again & ~term & (self._steps >= self.max_episode_steps)
            rew = np.where(again, 0.0, rew)
            self._done = term | trunc
            return obs, rew, term, trunc, {}

        def _restart(self, envs):
            """Envs `envs` back to their initial state, each with its next episode's seed."""
            sim = self.sim
            snap = sim.snapshot()
            self._episode[envs] += 1
            for name, v in self._initial.items():
                if np.ndim(v) and name in snap:
                    snap[name][envs] = v[envs]
            base = self._initial["seed"]
            snap["seed"][envs] = [_episode_seed(base[e], self._episode[e]) for e in envs]
            sim.restore(snap)

        def close(self, **kwargs):
            self.sim.close()

    return TaichiSOVectorEnv()


def make(body, controller=None, max_episode_steps=1000, reward=None, seed=0, **params):
    """One robot as a gymnasium.Env (the vector env with one env underneath)."""
    gym = _gymnasium()
    vec = make_vec(body, 1, controller=controller, max_episode_steps=max_episode_steps, reward=reward, seed=seed,
                   **params)

    class TaichiSOEnv(gym.Env):
        metadata = {"render_modes": []}

        def __init__(self):
            self.vec = vec
            self.observation_space = vec.single_observation_space
            self.action_space = vec.single_action_space

        def reset(self, *, seed=None, options=None):
            super().reset(seed=seed)
            obs, info = self.vec.reset(seed=seed)
            return obs[0], info

        def step(self, action):
            obs, rew, term, trunc, info = self.vec.step(np.asarray(action, dtype=np.float64)[None])
            if term[0] or trunc[0]:
                self.vec._done[:] = False          # a single env is reset by its user, not autoreset
            return obs[0], float(rew[0]), bool(term[0]), bool(trunc[0]), info

        def close(self):
            self.vec.close()

    return TaichiSOEnv()


# The built-in bodies with motors, as Gymnasium ids (test rigs left out).
GYM_IDS = {f"taichi_so/{''.join(w.capitalize() for w in name.split('_'))}-v0": name
           for name in ("twowheeled", "rail_wheel", "chain", "autistic", "hexapod", "humanoid", "humanoid_fixed",
                        "humanoid_rot")}
MAX_EPISODE_STEPS = 1000


def _make_registered(body, **kwargs):
    """gymnasium.make's entry point: the truncation is Gymnasium's TimeLimit (the spec's
    max_episode_steps, or make's), so the env itself does not truncate."""
    return make(body, max_episode_steps=kwargs.pop("max_episode_steps", 2**62), **kwargs)


def register_envs():
    """Register GYM_IDS with Gymnasium (done when this module is imported with Gymnasium installed)."""
    gym = _gymnasium()
    for env_id, body in GYM_IDS.items():
        if env_id not in gym.registry:
            gym.register(env_id, entry_point=f"{__name__}:_make_registered", vector_entry_point=f"{__name__}:make_vec",
                         max_episode_steps=MAX_EPISODE_STEPS, kwargs={"body": body})


try:
    import gymnasium as _gymnasium_module  # noqa: F401
except ImportError:                            # the ids appear once Gymnasium is installed
    pass
else:
    register_envs()
