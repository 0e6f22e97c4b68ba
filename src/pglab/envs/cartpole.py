"""Continuous cart-pole: a gymnasium 1.x port of the lab's ``cp_cont.py`` and a batched numpy twin.

The lab environment (seed 001's starter code, ``cp_cont.py``) is gymnasium's CartPole-v1 with a ``Box(-1, 1, (1,))``
action that is clipped and used directly as the force in newtons (so +-1 N instead of CartPole's +-10 N).
This port keeps the physics, thresholds, initial-state range and +1 survival reward of CartPole-v1, but uses the
gymnasium 1.x API: float32 observations (the lab returned float64, which gymnasium's checker rejects),
``terminated`` on failure only, and the 500-step cap from the registration's ``TimeLimit`` (``truncated``).

The equations of motion live once, in :func:`cartpole_dynamics`, which works on one state ``(4,)`` or a batch
``(N, 4)`` and is used by both :class:`ContinuousCartPoleEnv` and :class:`BatchedContinuousCartPole`.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Sequence

import gymnasium as gym
import numpy as np
from gymnasium import logger, spaces
from gymnasium.envs.classic_control import utils
from gymnasium.utils import seeding

from pglab.validation import check_real

# CartPole-v1 constants, written exactly as in gymnasium's classic_control/cartpole.py so the floats agree.
GRAVITY = 9.8
MASSCART = 1.0
MASSPOLE = 0.1
TOTAL_MASS = MASSPOLE + MASSCART
LENGTH = 0.5  # half the pole's length
POLEMASS_LENGTH = MASSPOLE * LENGTH
TAU = 0.02  # seconds per step
THETA_THRESHOLD_RADIANS = 12 * 2 * math.pi / 360
X_THRESHOLD = 2.4
RESET_LOW, RESET_HIGH = -0.05, 0.05

#: Observation bounds of CartPole-v1: twice the failure thresholds, infinite velocities.
OBS_HIGH = np.array([X_THRESHOLD * 2, np.inf, THETA_THRESHOLD_RADIANS * 2, np.inf], dtype=np.float32)


def cartpole_dynamics(state: np.ndarray, force, out: np.ndarray | None = None) -> np.ndarray:
    """One explicit-Euler step (tau = 0.02 s) of CartPole-v1's equations of motion.

    ``state`` is ``(x, x_dot, theta, theta_dot)`` with shape ``(4,)`` or ``(N, 4)`` (float64); ``force`` (newtons)
    is a scalar or has shape ``(N,)``. Every position and velocity is updated from the old derivatives, as in
    gymnasium. ``out`` may be ``state`` itself (in-place update); the new state is returned.
    """
    x, x_dot, theta, theta_dot = (state[..., k] for k in range(4))
    costheta = np.cos(theta)
    sintheta = np.sin(theta)
    temp = (force + POLEMASS_LENGTH * np.square(theta_dot) * sintheta) / TOTAL_MASS
    thetaacc = (GRAVITY * sintheta - costheta * temp) / (
        LENGTH * (4.0 / 3.0 - MASSPOLE * np.square(costheta) / TOTAL_MASS)
    )
    xacc = temp - POLEMASS_LENGTH * thetaacc * costheta / TOTAL_MASS
    if out is None:
        out = np.empty(np.shape(state), dtype=np.float64)
    # Safe in place: each line reads only components that later lines overwrite.
    out[..., 0] = x + TAU * x_dot
    out[..., 1] = x_dot + TAU * xacc
    out[..., 2] = theta + TAU * theta_dot
    out[..., 3] = theta_dot + TAU * thetaacc
    return out


def cartpole_failed(state: np.ndarray) -> np.ndarray:
    """Failure test of CartPole-v1: |x| > 2.4 or |theta| > 12 degrees; shape ``()`` or ``(N,)`` bool."""
    x, theta = state[..., 0], state[..., 2]
    return (
        (x < -X_THRESHOLD)
        | (x > X_THRESHOLD)
        | (theta < -THETA_THRESHOLD_RADIANS)
        | (theta > THETA_THRESHOLD_RADIANS)
    )


def survival_reward(clipped_action: np.ndarray, action_penalty: float) -> np.ndarray:
    """Reward ``1 - action_penalty * a**2`` of the *clipped* action ``a`` (the one turned into force).

    With ``action_penalty == 0`` this is exactly 1 (no ``0 * inf`` for huge unbounded actions).
    """
    if action_penalty == 0.0:
        return np.ones_like(clipped_action)
    return 1.0 - action_penalty * np.square(clipped_action)


def _check_options(
    owner: str, force_scale: float, action_bound: float | None, action_penalty: float
) -> tuple[float, float | None, float]:
    """Validate the shared options; return them as floats (``action_bound`` rounded to the float32 Box bound)."""
    force_scale = check_real(owner, "force_scale", force_scale, 0.0, low_open=True)
    if action_bound is not None:  # None: unbounded
        action_bound = check_real(
            owner, "action_bound", action_bound, 0.0, float(np.finfo(np.float32).max), low_open=True
        )
        # Clip to exactly the float32 bound the agent sees in action_space, so in-space actions are untouched.
        action_bound = float(np.float32(action_bound))
    action_penalty = check_real(owner, "action_penalty", action_penalty, 0.0)
    return force_scale, action_bound, action_penalty


def _finite_actions(owner: str, action, shapes: tuple[tuple[int, ...], ...]) -> np.ndarray:
    """``action`` as a float64 array of one of ``shapes``, all finite, else a ValueError naming the problem."""
    try:
        a = np.asarray(action, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise TypeError(f"{owner}: action must be a numeric array, got {action!r}") from e
    if a.shape not in shapes:
        allowed = " or ".join(str(s) for s in shapes)
        raise ValueError(f"{owner}: action must have shape {allowed}, got shape {a.shape}: {action!r}")
    bad = np.flatnonzero(~np.isfinite(a))
    if bad.size:
        raise ValueError(f"{owner}: action must be finite, got {a.flat[bad[0]]} at flat index {bad[0]}")
    return a


def _action_space(action_bound: float | None) -> spaces.Box:
    bound = np.inf if action_bound is None else action_bound
    return spaces.Box(-bound, bound, shape=(1,), dtype=np.float32)


class ContinuousCartPoleEnv(gym.Env):
    """CartPole-v1 with a continuous force: the lab's continuous cart-pole (seed 001, ``cp_cont.py``).

    Action: ``Box(-action_bound, action_bound, (1,), float32)``, clipped to that box before use; the force on the
    cart is ``force_scale * clipped_action`` newtons (defaults: bound 1, scale 1 N, i.e. the lab's +-1 N; with
    ``force_scale=10`` actions +-1 are CartPole-v1's pushes). Observation, physics, failure thresholds
    (|x| > 2.4, |theta| > 12 deg) and initial state U(-0.05, 0.05)^4 are those of CartPole-v1.

    Reward: ``1 - action_penalty * a**2`` per step, including the failing step, where ``a`` is the *clipped*
    action (in action units, not newtons) -- the lab's Question 2.2 mitigation; with the default penalty 0 it is
    the +1 survival reward. Stepping after ``terminated`` raises ``RuntimeError`` (call ``reset()``), as the
    tabular envs do (gymnasium's CartPole only warns).
    The env has no step cap: ``pglab/ContinuousCartPole-v0`` adds ``TimeLimit(500)`` (``truncated``).

    Options (keyword-only):
        force_scale: newtons per action unit, > 0.
        action_bound: half-width of the action box, > 0, or ``None`` for an unbounded ``Box(-inf, inf)`` action
            (nothing is clipped; for pglab's own Gaussian-policy algorithms -- Stable-Baselines3 refuses it,
            since every SB3 algorithm requires finite Box bounds).
        action_penalty: coefficient of the quadratic action penalty, >= 0.
        render_mode: ``None`` or ``"rgb_array"`` (a numpy-drawn (400, 600, 3) uint8 frame in the layout of
            gymnasium's CartPole picture; no window).

    ``reset(options={"low": ..., "high": ...})`` changes the initial-state range, as in CartPole-v1.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 50}

    def __init__(
        self,
        *,
        force_scale: float = 1.0,
        action_bound: float | None = 1.0,
        action_penalty: float = 0.0,
        render_mode: str | None = None,
    ):
        name = type(self).__name__
        self.force_scale, self.action_bound, self.action_penalty = _check_options(
            name, force_scale, action_bound, action_penalty
        )
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise ValueError(f"{name}.render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.render_mode = render_mode
        self.action_space = _action_space(self.action_bound)
        self.observation_space = spaces.Box(-OBS_HIGH, OBS_HIGH, dtype=np.float32)
        self.state: np.ndarray | None = None
        self._terminated = False

    def step(self, action):
        if self.state is None:
            raise RuntimeError("ContinuousCartPoleEnv: call reset() before step()")
        if self._terminated:
            raise RuntimeError(
                "ContinuousCartPoleEnv: step() after the episode terminated; call reset() first"
            )
        a = _finite_actions(type(self).__name__, action, ((1,),))
        if self.action_bound is not None:
            a = np.clip(a, -self.action_bound, self.action_bound)
        self.state = cartpole_dynamics(self.state, self.force_scale * a[0])
        self._terminated = bool(cartpole_failed(self.state))
        reward = float(survival_reward(a[0], self.action_penalty))  # the failing step is still rewarded
        return self.state.astype(np.float32), reward, self._terminated, False, {}

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        low, high = utils.maybe_parse_reset_bounds(options, RESET_LOW, RESET_HIGH)
        self.state = self.np_random.uniform(low=low, high=high, size=(4,))
        self._terminated = False
        return self.state.astype(np.float32), {}

    def render(self):
        if self.render_mode is None:
            logger.warn(
                "ContinuousCartPoleEnv.render() called with render_mode=None; pass render_mode='rgb_array'."
            )
            return None
        if self.state is None:
            return None
        return render_frame(self.state)


def render_frame(state: np.ndarray, width: int = 600, height: int = 400) -> np.ndarray:
    """Draw a cart-pole state as an ``(height, width, 3)`` uint8 image, laid out like gymnasium's CartPole frame.

    Track at 100 px from the bottom, 50x30 px cart, 10 px wide pole of length ``scale * 2 * LENGTH``,
    ``scale = width / 4.8`` pixels per metre; same colours as gymnasium. No anti-aliasing.
    """
    scale = width / (2 * X_THRESHOLD)
    cart_x = float(state[0]) * scale + width / 2.0
    track_y, axle_y = 100, 100 + 30 / 4.0
    px = np.arange(width, dtype=np.float64)[None, :]
    py = (height - 1 - np.arange(height, dtype=np.float64))[:, None]  # y up, as before gymnasium's flip

    img = np.full((height, width, 3), 255, dtype=np.uint8)
    img[(np.abs(px - cart_x) <= 25) & (np.abs(py - track_y) <= 15)] = (0, 0, 0)
    sin_t, cos_t = math.sin(float(state[2])), math.cos(float(state[2]))
    dx, dy = px - cart_x, py - axle_y
    along, across = dx * sin_t + dy * cos_t, dx * cos_t - dy * sin_t  # pole frame: theta > 0 leans right
    img[(along >= -5) & (along <= scale * 2 * LENGTH - 5) & (np.abs(across) <= 5)] = (202, 152, 101)
    img[(px - int(cart_x)) ** 2 + (py - int(axle_y)) ** 2 <= 25] = (129, 132, 203)
    img[height - 1 - track_y, :] = (0, 0, 0)
    return img


class BatchedContinuousCartPole:
    """``num_envs`` independent continuous cart-poles stepped at once in numpy (for fast multi-run training).

    Each env behaves exactly like ``gym.make("pglab/ContinuousCartPole-v0", <same options>,
    max_episode_steps=max_episode_steps)`` that is reset once with ``reset(seed=seeds[i])`` and then with
    ``reset()`` (no seed) after every episode: env ``i`` owns the generator ``gymnasium.utils.seeding.np_random(
    seeds[i])`` and draws each new initial state from it; the state is float64 like gymnasium's, so the numbers
    agree exactly.

    Auto-reset contract (SAME-STEP): ``step`` returns ``(obs, reward, terminated, truncated, final_obs)``.
        - ``final_obs[i]`` is the observation reached by this step's transition for every env (use it to
          bootstrap ``V(s')``); ``obs[i]`` is the observation to act on next.
        - ``terminated[i]``: the pole failed on this step. ``truncated[i]``: this step was the
          ``max_episode_steps``-th of the episode (like ``TimeLimit``, both can be True on the same step).
        - Envs with ``terminated | truncated`` are reset within the same step: their ``obs[i]`` is the new
          initial observation and ``final_obs[i]`` the last observation of the finished episode; elsewhere
          ``obs[i] == final_obs[i]``.
        - ``reward[i]`` (float64) is the reward of this step's transition (the failing step is rewarded).
        - ``episode_steps[i]`` counts the steps of env ``i``'s current episode (0 right after a reset), so a
          finished episode's length is ``episode_steps[i] + 1`` read before the step that ended it.
    Returned arrays are fresh (safe to keep); the state buffer is preallocated and updated in place.
    """

    def __init__(
        self,
        num_envs: int,
        *,
        force_scale: float = 1.0,
        action_bound: float | None = 1.0,
        action_penalty: float = 0.0,
        max_episode_steps: int = 500,
    ):
        name = type(self).__name__
        if isinstance(num_envs, bool) or not isinstance(num_envs, numbers.Integral) or num_envs < 1:
            raise ValueError(f"{name}.num_envs must be an int >= 1, got {num_envs!r}")
        if (
            isinstance(max_episode_steps, bool)
            or not isinstance(max_episode_steps, numbers.Integral)
            or max_episode_steps < 1
        ):
            raise ValueError(f"{name}.max_episode_steps must be an int >= 1, got {max_episode_steps!r}")
        self.num_envs = int(num_envs)
        self.max_episode_steps = int(max_episode_steps)
        self.force_scale, self.action_bound, self.action_penalty = _check_options(
            name, force_scale, action_bound, action_penalty
        )
        self.single_action_space = _action_space(self.action_bound)
        self.single_observation_space = spaces.Box(-OBS_HIGH, OBS_HIGH, dtype=np.float32)
        self._action_shapes = ((self.num_envs,), (self.num_envs, 1))
        self.state = np.zeros((self.num_envs, 4), dtype=np.float64)
        self._steps = np.zeros(self.num_envs, dtype=np.int64)
        self._rngs: list[np.random.Generator] | None = None

    @property
    def episode_steps(self) -> np.ndarray:
        """Steps taken in each env's current episode, shape ``(num_envs,)`` (a copy)."""
        return self._steps.copy()

    def reset(self, seeds: Sequence[int]) -> np.ndarray:
        """Seed env ``i`` with ``seeds[i]`` (as ``Env.reset(seed=...)`` does) and draw its initial state."""
        name = type(self).__name__
        seeds = list(seeds)
        if len(seeds) != self.num_envs:
            raise ValueError(f"{name}.reset: need {self.num_envs} seeds (one per env), got {len(seeds)}")
        for s in seeds:
            if isinstance(s, bool) or not isinstance(s, numbers.Integral) or s < 0:
                raise ValueError(f"{name}.reset: seeds must be ints >= 0, got {s!r}")
        self._rngs = [seeding.np_random(int(s))[0] for s in seeds]
        for i in range(self.num_envs):
            self._reset_env(i)
        return self.state.astype(np.float32)

    def _reset_env(self, i: int) -> None:
        self.state[i] = self._rngs[i].uniform(low=RESET_LOW, high=RESET_HIGH, size=(4,))
        self._steps[i] = 0

    def step(self, actions):
        """Step all envs with ``actions`` of shape ``(N,)`` or ``(N, 1)``; see the class docstring."""
        if self._rngs is None:
            raise RuntimeError(f"{type(self).__name__}: call reset(seeds) before step()")
        a = _finite_actions(type(self).__name__, actions, self._action_shapes).reshape(self.num_envs)
        if self.action_bound is not None:
            a = np.clip(a, -self.action_bound, self.action_bound)
        cartpole_dynamics(self.state, self.force_scale * a, out=self.state)
        terminated = cartpole_failed(self.state)
        reward = survival_reward(a, self.action_penalty)
        self._steps += 1
        truncated = self._steps >= self.max_episode_steps
        final_obs = self.state.astype(np.float32)
        done = np.flatnonzero(terminated | truncated)
        for i in done:
            self._reset_env(i)
        obs = final_obs.copy()
        obs[done] = self.state[done]
        return obs, reward, terminated, truncated, final_obs
