"""Batched numpy twins of gymnasium's MountainCar-v0, Pendulum-v1, CartPole-v1 and Acrobot-v1: R copies at once.

Each twin repeats gymnasium 1.4's float64 arithmetic operation for operation (``mountain_car.py``,
``pendulum.py``, ``cartpole.py``, ``acrobot.py``), so a copy started from the same state and fed the same actions returns the same
observations, rewards and flags as ``gym.make(...)`` step for step (``tests/test_classic_batched.py``).
Copy ``i`` draws its start states from its own generator ``rngs[i]`` with gymnasium's call, so
``reset(rngs=[np.random.default_rng(seed)])`` starts where ``env.reset(seed=seed)`` does.

There is no auto-reset: :meth:`step` reports ``terminated`` / ``truncated`` and the caller resets the copies
it chooses (:meth:`reset` with a mask), as a learner must see the real next state of a finished episode.
``max_episode_steps`` is gymnasium's TimeLimit: a step is truncated when the copy's episode reaches that
length without terminating (``None`` = no limit, as ``gym.make(id, max_episode_steps=None)`` / ``.unwrapped``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from pglab.envs.cartpole import RESET_HIGH, RESET_LOW, cartpole_dynamics, cartpole_failed


def _check_n_envs(owner: str, n_envs: int) -> int:
    if isinstance(n_envs, bool) or not isinstance(n_envs, (int, np.integer)) or n_envs < 1:
        raise ValueError(f"{owner}.n_envs must be a positive int, got {n_envs!r}")
    return int(n_envs)


def _check_limit(owner: str, max_episode_steps: int | None) -> int | None:
    if max_episode_steps is None:
        return None
    if isinstance(max_episode_steps, bool) or not isinstance(max_episode_steps, (int, np.integer)):
        raise ValueError(
            f"{owner}.max_episode_steps must be a positive int or None, got {max_episode_steps!r}"
        )
    if max_episode_steps < 1:
        raise ValueError(
            f"{owner}.max_episode_steps must be a positive int or None, got {max_episode_steps!r}"
        )
    return int(max_episode_steps)


def _scalar_square(x: np.ndarray) -> np.ndarray:
    """``x ** 2`` element by element as gymnasium computes it on numpy scalars, i.e. with C ``pow``.

    ``np.float64 ** 2`` calls libm ``pow``, which differs from the array loop's ``x * x`` in the last bit for
    about 0.1% of inputs; Pendulum-v1 squares scalars, so the twin does too (R is small: a list is cheap).
    """
    return np.array([math.pow(v, 2) for v in x.tolist()])


class _BatchedClassic:
    """Shared bookkeeping: state (R, state_dim) float64, per-copy elapsed steps and the TimeLimit."""

    state_dim = 2

    def __init__(self, n_envs: int, max_episode_steps: int | None = None) -> None:
        owner = type(self).__name__
        self.n_envs = _check_n_envs(owner, n_envs)
        self.max_episode_steps = _check_limit(owner, max_episode_steps)
        self.state = np.zeros((self.n_envs, self.state_dim))
        self.elapsed = np.zeros(self.n_envs, dtype=np.int64)

    def _draw_start(self, rng: np.random.Generator) -> np.ndarray:
        raise NotImplementedError

    def observation(self) -> np.ndarray:
        raise NotImplementedError

    def reset(self, rngs: Sequence[np.random.Generator], mask: np.ndarray | None = None) -> np.ndarray:
        """Restart the copies where ``mask`` (all if None), copy ``i`` drawing from ``rngs[i]``; return obs."""
        if len(rngs) != self.n_envs:
            raise ValueError(f"{type(self).__name__}.reset needs {self.n_envs} generators, got {len(rngs)}")
        which = range(self.n_envs) if mask is None else np.flatnonzero(mask).tolist()
        for i in which:
            self.state[i] = self._draw_start(rngs[i])
            self.elapsed[i] = 0
        return self.observation()

    def set_state(self, state: np.ndarray) -> np.ndarray:
        """Put every copy in ``state`` (R, state_dim) (as assigning ``env.unwrapped.state``); return obs."""
        state = np.asarray(state, dtype=np.float64)
        if state.shape != (self.n_envs, self.state_dim):
            raise ValueError(
                f"{type(self).__name__}.set_state: state must have shape ({self.n_envs}, {self.state_dim})"
            )
        self.state = state.copy()
        return self.observation()

    def keep(self, mask: np.ndarray) -> None:
        """Drop the copies where ``mask`` is False (e.g. learners that finished); the others are unchanged."""
        self.state, self.elapsed = self.state[mask], self.elapsed[mask]
        self.n_envs = len(self.state)

    def _discrete_action(self, action, n_actions: int) -> np.ndarray:
        """``action`` as an array, if it holds one int in ``{0, ..., n_actions - 1}`` per copy."""
        action = np.asarray(action)
        if (
            action.shape != (self.n_envs,)
            or action.dtype.kind not in "iu"
            or not (0 <= action.min() <= action.max() < n_actions)
        ):
            allowed = ", ".join(str(a) for a in range(n_actions))
            raise ValueError(
                f"{type(self).__name__}.step: action must be {self.n_envs} ints in {{{allowed}}}, got {action!r}"
            )
        return action

    def _time_limit(self, terminated: np.ndarray) -> np.ndarray:
        """Advance the episode clocks; truncated = the limit is reached without termination."""
        self.elapsed += 1
        if self.max_episode_steps is None:
            return np.zeros(self.n_envs, dtype=bool)
        return (self.elapsed >= self.max_episode_steps) & ~terminated


class BatchedMountainCar(_BatchedClassic):
    """R copies of MountainCar-v0 (``goal_velocity = 0``); actions in {0, 1, 2} = push left, none, right.

    Observation (position, velocity) as float32; reward -1 every step; terminated when position >= 0.5.
    """

    min_position, max_position, max_speed, goal_position = -1.2, 0.6, 0.07, 0.5
    force, gravity = 0.001, 0.0025

    def _draw_start(self, rng: np.random.Generator) -> np.ndarray:
        return np.array([rng.uniform(low=-0.6, high=-0.4), 0])

    def observation(self) -> np.ndarray:
        return self.state.astype(np.float32)

    def step(self, action: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """One step of every copy; returns (obs, reward, terminated, truncated), each with leading axis R."""
        action = self._discrete_action(action, 3)
        # np.minimum(np.maximum(.)) is np.clip's result, without its per-call overhead
        position, velocity = self.state[:, 0], self.state[:, 1]
        velocity = velocity + ((action - 1) * self.force + np.cos(3 * position) * (-self.gravity))
        velocity = np.minimum(np.maximum(velocity, -self.max_speed), self.max_speed)
        position = np.minimum(np.maximum(position + velocity, self.min_position), self.max_position)
        velocity[(position == self.min_position) & (velocity < 0)] = 0.0
        terminated = (position >= self.goal_position) & (velocity >= 0)
        self.state = np.column_stack([position, velocity])
        reward = np.full(self.n_envs, -1.0)
        return self.observation(), reward, terminated, self._time_limit(terminated)


class BatchedPendulum(_BatchedClassic):
    """R copies of Pendulum-v1 (g = 10): state (theta, theta_dot), torque clipped to [-2, 2].

    Observation (cos theta, sin theta, theta_dot) as float32 (pole length ``length``, l in gymnasium); reward -(theta_n^2 + 0.1 theta_dot^2 + 0.001 u^2)
    with theta_n the angle wrapped to [-pi, pi); never terminates (Pendulum-v1's limit is 200 steps).
    """

    max_speed, max_torque, dt, g, m, length = 8.0, 2.0, 0.05, 10.0, 1.0, 1.0
    start_high = np.array([np.pi, 1.0])
    """Pendulum-v1's reset box: theta ~ U[-pi, pi], theta_dot ~ U[-1, 1]."""

    def _draw_start(self, rng: np.random.Generator) -> np.ndarray:
        return rng.uniform(low=-self.start_high, high=self.start_high)

    def observation(self) -> np.ndarray:
        theta, theta_dot = self.state[:, 0], self.state[:, 1]
        return np.stack([np.cos(theta), np.sin(theta), theta_dot], axis=1).astype(np.float32)

    def step(self, action: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """One step with torques ``action`` (R,) (float64, as ``env.step(np.array([u]))``); returns
        (obs, reward, terminated, truncated)."""
        u = np.asarray(action, dtype=np.float64)
        if u.shape != (self.n_envs,) or np.isnan(u).any():  # +-inf is clipped, as gymnasium does
            raise ValueError(
                f"BatchedPendulum.step: action must be {self.n_envs} torques (not NaN), got {action!r}"
            )
        th, thdot = self.state[:, 0], self.state[:, 1]
        g, m, length, dt = self.g, self.m, self.length, self.dt
        u = np.clip(u, -self.max_torque, self.max_torque)
        angle = ((th + np.pi) % (2 * np.pi)) - np.pi  # gymnasium's angle_normalize
        costs = _scalar_square(angle) + 0.1 * _scalar_square(thdot) + 0.001 * _scalar_square(u)
        newthdot = thdot + (3 * g / (2 * length) * np.sin(th) + 3.0 / (m * length**2) * u) * dt
        newthdot = np.clip(newthdot, -self.max_speed, self.max_speed)
        newth = th + newthdot * dt
        self.state = np.stack([newth, newthdot], axis=1)
        terminated = np.zeros(self.n_envs, dtype=bool)
        return self.observation(), -costs, terminated, self._time_limit(terminated)


class BatchedCartPole(_BatchedClassic):
    """R copies of CartPole-v1; actions in {0, 1} = push left, right (10 N).

    The physics is :func:`pglab.envs.cartpole.cartpole_dynamics` (CartPole-v1's explicit Euler step, written
    once for the continuous cart-pole too). Observation (x, x_dot, theta, theta_dot) as float32; reward +1 every
    step, the failing one included; terminated when |x| > 2.4 or |theta| > 12 degrees.
    """

    state_dim = 4
    force_mag = 10.0

    def _draw_start(self, rng: np.random.Generator) -> np.ndarray:
        return rng.uniform(low=RESET_LOW, high=RESET_HIGH, size=(4,))

    def observation(self) -> np.ndarray:
        return self.state.astype(np.float32)

    def step(self, action: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """One step of every copy; returns (obs, reward, terminated, truncated), each with leading axis R."""
        action = self._discrete_action(action, 2)
        force = np.where(action == 1, self.force_mag, -self.force_mag)
        cartpole_dynamics(self.state, force, out=self.state)
        terminated = cartpole_failed(self.state)
        return self.observation(), np.ones(self.n_envs), terminated, self._time_limit(terminated)


class BatchedAcrobot(_BatchedClassic):
    """R copies of Acrobot-v1 (``book`` dynamics, no torque noise); actions in {0, 1, 2} = torque -1, 0, +1.

    State (theta1, theta2, dtheta1, dtheta2) integrated over dt = 0.2 s by one RK4 step, angles wrapped to
    [-pi, pi], velocities clipped; observation (cos theta1, sin theta1, cos theta2, sin theta2, dtheta1,
    dtheta2) as float32; reward -1 per step, 0 on the step that reaches the goal height (terminated).
    gymnasium keeps a reset state in float32 and so computes that observation's cosines in float32: copies
    whose state is such a fresh start (``fresh``) do the same.
    """

    state_dim = 4
    dt = 0.2
    link_length_1, link_mass_1, link_mass_2 = 1.0, 1.0, 1.0
    link_com_pos_1, link_com_pos_2, link_moi = 0.5, 0.5, 1.0
    max_vel_1, max_vel_2 = 4 * math.pi, 9 * math.pi
    avail_torque = np.array([-1.0, 0.0, 1.0])

    def __init__(self, n_envs: int, max_episode_steps: int | None = None) -> None:
        super().__init__(n_envs, max_episode_steps)
        self.fresh = np.zeros(self.n_envs, dtype=bool)

    def _draw_start(self, rng: np.random.Generator) -> np.ndarray:
        return rng.uniform(low=-0.1, high=0.1, size=(4,)).astype(np.float32)

    def reset(self, rngs: Sequence[np.random.Generator], mask: np.ndarray | None = None) -> np.ndarray:
        self.fresh[slice(None) if mask is None else mask] = True
        return super().reset(rngs, mask)

    def keep(self, mask: np.ndarray) -> None:
        self.fresh = self.fresh[mask]
        super().keep(mask)

    def set_state(self, state: np.ndarray) -> np.ndarray:
        self.fresh[:] = False
        return super().set_state(state)

    @staticmethod
    def _features(state: np.ndarray) -> np.ndarray:
        theta1, theta2 = state[:, 0].copy(), state[:, 1].copy()
        return np.stack(
            [np.cos(theta1), np.sin(theta1), np.cos(theta2), np.sin(theta2), state[:, 2], state[:, 3]], axis=1
        )

    def observation(self) -> np.ndarray:
        obs = self._features(self.state).astype(np.float32)
        if self.fresh.any():
            obs[self.fresh] = self._features(self.state[self.fresh].astype(np.float32))
        return obs

    def _dsdt(self, y: np.ndarray) -> np.ndarray:
        """gymnasium's ``_dsdt`` of the augmented states ``y`` (R, 5) = (state, torque), term by term."""
        m1, m2, l1 = self.link_mass_1, self.link_mass_2, self.link_length_1
        lc1, lc2, I1, I2 = self.link_com_pos_1, self.link_com_pos_2, self.link_moi, self.link_moi  # noqa: N806
        g, pi = 9.8, math.pi
        theta1, theta2, dtheta1, dtheta2, a = (y[:, k].copy() for k in range(5))
        cos_theta2, sin_theta2 = np.cos(theta2), np.sin(theta2)
        d1 = m1 * lc1**2 + m2 * (l1**2 + lc2**2 + 2 * l1 * lc2 * cos_theta2) + I1 + I2
        d2 = m2 * (lc2**2 + l1 * lc2 * cos_theta2) + I2
        phi2 = m2 * lc2 * g * np.cos(theta1 + theta2 - pi / 2.0)
        phi1 = (
            -m2 * l1 * lc2 * _scalar_square(dtheta2) * sin_theta2
            - 2 * m2 * l1 * lc2 * dtheta2 * dtheta1 * sin_theta2
            + (m1 * lc1 + m2 * l1) * g * np.cos(theta1 - pi / 2)
            + phi2
        )
        ddtheta2 = (a + d2 / d1 * phi1 - m2 * l1 * lc2 * _scalar_square(dtheta1) * sin_theta2 - phi2) / (
            m2 * lc2**2 + I2 - _scalar_square(d2) / d1
        )
        ddtheta1 = -(d2 * ddtheta2 + phi1) / d1
        return np.stack([dtheta1, dtheta2, ddtheta1, ddtheta2, np.zeros(len(y))], axis=1)

    def step(self, action: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """One step of every copy; returns (obs, reward, terminated, truncated), each with leading axis R."""
        action = self._discrete_action(action, 3)
        y0 = np.column_stack([self.state, self.avail_torque[action]])
        dt = self.dt
        dt2 = dt / 2.0
        k1 = self._dsdt(y0)
        k2 = self._dsdt(y0 + dt2 * k1)
        k3 = self._dsdt(y0 + dt2 * k2)
        k4 = self._dsdt(y0 + dt * k3)
        state = (y0 + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4))[:, :4]
        for angle in (state[:, 0], state[:, 1]):  # gymnasium's wrap(x, -pi, pi), a loop per copy
            while (over := angle > math.pi).any():
                angle[over] -= 2 * math.pi
            while (under := angle < -math.pi).any():
                angle[under] += 2 * math.pi
        state[:, 2] = np.minimum(np.maximum(state[:, 2], -self.max_vel_1), self.max_vel_1)
        state[:, 3] = np.minimum(np.maximum(state[:, 3], -self.max_vel_2), self.max_vel_2)
        self.state = np.ascontiguousarray(state)
        self.fresh[:] = False
        theta1, theta2 = self.state[:, 0].copy(), self.state[:, 1].copy()
        terminated = -np.cos(theta1) - np.cos(theta2 + theta1) > 1.0
        reward = np.where(terminated, 0.0, -1.0)
        return self.observation(), reward, terminated, self._time_limit(terminated)
