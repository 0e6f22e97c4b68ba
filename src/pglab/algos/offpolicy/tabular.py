"""Off-policy linear actor-critics of seed 000: Degris et al.'s Off-PAC(lambda), the gradient actor-critic
GAC(lambda), and Q-learning for the short corridor's "Q-learning cannot learn the optimum".

Notation (reference ``offpolicy_actor_critic.md`` §1, §3.3): behaviour b, target pi_theta, raw importance ratio
rho_t = pi(A_t|S_t) / b(A_t|S_t) (never clipped or normalised), features phi, critic V-hat = w . phi
(V-hat(terminal) = 0), delta_t = R_{t+1} + gamma w . phi(S_{t+1}) - w . phi(S_t), score g_t = grad ln pi(A_t|S_t).
Every trace restarts at an episode's first step (c_0 = 0). A time-limit truncation bootstraps on phi(S_{t+1}).

GAC(lambda) (reference §3.3, reconstruction; with c_t = gamma lambda rho_{t-1})::

    e_t   = phi(S_t) + c_t e_{t-1}          critic trace           (lambda_critic)
    F_t   = i(S_t)   + c_t F_{t-1}          emphasis (follow-on)   (lambda_actor)
    psi_t = F_t g_t  + c_t psi_{t-1}        actor trace            (lambda_actor)
    w    += alpha rho_t delta_t e_t         (TD(lambda) critic)
    theta+= beta  rho_t delta_t psi_t

Off-PAC(lambda) (Degris, White & Sutton 2012, Algorithm 1) is the same with F_t = 1: its actor trace
z_u = rho (g + gamma lambda z_u) is rho_t psi_t. Its critic is GTD(lambda) with secondary weights h::

    w += alpha   [rho delta e - gamma (1 - lambda) rho (h . e) phi(S_{t+1})]
    h += alpha_h [rho delta e - (h . phi(S_t)) phi(S_t)]

(optional for GAC; a plain TD critic gives the deck's form of Off-PAC). At lambda = 0 GAC and Off-PAC coincide.

The engine runs R independent runs in lockstep (arrays of shape (R, ...)). Because the behaviour policy does not
depend on the learner, behaviour data is sampled a block at a time (:class:`TabularBatchEnv`) and the learner
(:class:`LinearOffPolicyActorCritic`) then walks through it step by step. Run ``seed`` draws all its random
numbers from ``numpy.random.default_rng(seed)`` in a fixed order, so ``run_many(seeds)`` equals
``[run(s) for s in seeds]`` number for number. ``run_group(pairs)`` (what :func:`pglab.sweep.run_sweep` calls)
also batches configs that differ only in their lambdas and step sizes (:data:`PER_RUN_FIELDS`): the corridor's
lambda sweep trains as one batch per worker, about 3x cheaper per run-step than a batch per lambda.
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass, fields

import gymnasium as gym
import numpy as np
import pandas as pd
from gymnasium.envs.registration import load_env_creator
from tqdm.auto import tqdm

import pglab  # noqa: F401  (registers the pglab environments)
from pglab.envs.finite import FiniteMDPEnv
from pglab.mdp import TabularMDP, check_policy
from pglab.policies import LinearGaussianPolicy, LinearSoftmaxPolicy
from pglab.results import RunResult, episodes_frame
from pglab.validation import check_choice, check_int, check_real, check_seeds

CRITICS = ("td", "gtd")
INTERESTS = ("excursion", "start")
FEATURES = ("model", "one_hot")
_PREPARE_FLOATS = 1 << 21
"""Bound on the floats of per-step learner inputs prepared at once (about 16 MB per array)."""
TAIL_FRACTION = 0.2
"""Share of the trace averaged into the ``tail_*`` scalars (the last-20% average of reference §5)."""


# --------------------------------------------------------------------------------------------------
# Behaviour data: R runs of a tabular MDP in lockstep
# --------------------------------------------------------------------------------------------------


@dataclass
class Block:
    """T consecutive behaviour steps of R runs; arrays of shape (T, R)."""

    obs: np.ndarray
    action: np.ndarray
    reward: np.ndarray
    next_obs: np.ndarray
    """The next state's index (the terminal index after termination; the real next state after truncation)."""
    terminated: np.ndarray
    truncated: np.ndarray
    first: np.ndarray
    """True where the step is the first of an episode (traces restart)."""
    b_prob: np.ndarray
    """b(A_t|S_t) of the action taken."""


def _cumulative(probs: np.ndarray) -> np.ndarray:
    """Row-wise cumulative probabilities whose last entry is exactly 1 (so a uniform u < 1 always lands)."""
    cumulative = np.cumsum(probs, axis=-1)
    return cumulative / cumulative[..., -1:]  # entries from the last positive one on are exactly 1


def _categorical(cumulative_rows: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Index i with cumulative[i-1] <= u < cumulative[i], row by row."""
    return (u[:, None] >= cumulative_rows).sum(axis=1)


class TabularBatchEnv:
    """R copies of a :class:`TabularMDP` with auto-reset; features phi(obs) with phi(terminal) = 0.

    Observations are state indices; index ``n_states`` is the terminal state. ``max_episode_steps`` truncates
    (gymnasium's TimeLimit semantics: the truncated step keeps its real next state). A behaviour step
    (:meth:`collect`) uses two uniforms per run: one for the pair (action, next state), one for the start state
    if the episode ends there. :meth:`step` (for learners that choose the action) uses one for the next state
    and one for the start state.
    """

    def __init__(
        self,
        model: TabularMDP,
        behaviour: np.ndarray,
        n_runs: int,
        max_episode_steps: int | None = None,
        features: np.ndarray | None = None,
    ) -> None:
        self.model = model
        self.behaviour = check_policy(model, behaviour, "behaviour")
        self.n_runs = int(n_runs)
        self.max_episode_steps = max_episode_steps
        phi = model.features if features is None else np.asarray(features, dtype=np.float64)
        self.probe_features = phi
        self.probe_names = model.state_names or tuple(f"s{i}" for i in range(model.n_states))
        self.action_names = model.action_names or tuple(f"a{i}" for i in range(model.n_actions))
        self.action_space = gym.spaces.Discrete(model.n_actions)
        self.n_features = phi.shape[1]
        self._phi = np.vstack([phi, np.zeros((1, self.n_features))])
        self.terminal = n_next = model.n_states  # next-state indices 0..n_states, the last one terminal
        next_probs = np.concatenate([model.P, model.termination.T[:, :, None]], axis=2)  # [a, s, s2]
        self._next = _cumulative(next_probs)
        # joint behaviour outcome j = a * (n_states + 1) + s2 of a step from s: b(a|s) P(s2|s, a)
        self._joint = _cumulative(
            (self.behaviour.T[:, :, None] * next_probs).transpose(1, 0, 2).reshape(model.n_states, -1)
        )
        self._joint_action = np.arange(self._joint.shape[1]) // (n_next + 1)
        self._joint_next = np.arange(self._joint.shape[1]) % (n_next + 1)
        self._start = _cumulative(model.mu0)
        self.state = np.zeros(self.n_runs, dtype=np.int64)
        self.first = np.ones(self.n_runs, dtype=bool)
        self.elapsed = np.zeros(self.n_runs, dtype=np.int64)

    def features(self, obs: np.ndarray) -> np.ndarray:
        """phi(obs), shape (*obs.shape, n_features)."""
        return self._phi[obs]

    def reset(self, u: np.ndarray) -> None:
        """Start every run from mu0, using one uniform per run."""
        self.state = np.searchsorted(self._start, u, side="right")
        self.first = np.ones(self.n_runs, dtype=bool)
        self.elapsed = np.zeros(self.n_runs, dtype=np.int64)

    def _advance(self, next_obs: np.ndarray, start: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Move to next_obs, restarting finished episodes at ``start``; return (terminated, truncated)."""
        terminated = next_obs == self.terminal
        if self.max_episode_steps:
            self.elapsed += 1
            truncated = ~terminated & (self.elapsed == self.max_episode_steps)
            done = terminated | truncated
            self.elapsed[done] = 0
        else:
            truncated, done = np.zeros_like(terminated), terminated
        self.state = np.where(done, start, next_obs)
        self.first = done
        return terminated, truncated

    def step(self, action: np.ndarray, u_next: np.ndarray, u_start: np.ndarray):
        """One step of every run with the given actions. Returns (next_obs, reward, terminated, truncated)."""
        next_obs = _categorical(self._next[action, self.state], u_next)
        reward = self.model.R[self.state, action]
        terminated, truncated = self._advance(next_obs, np.searchsorted(self._start, u_start, side="right"))
        return next_obs, reward, terminated, truncated

    def collect(self, n_steps: int, rngs: list[np.random.Generator]) -> Block:
        """``n_steps`` behaviour steps of every run (run r draws from ``rngs[r]``)."""
        u = np.stack([rng.random((n_steps, 2)) for rng in rngs], axis=1)
        # the joint outcome a step from each state would have, and the start state of a restart, for every t, r
        outcome = np.stack([np.searchsorted(row, u[:, :, 0], side="right") for row in self._joint], axis=1)
        outcome_next = self._joint_next[outcome]  # (T, S, R)
        starts = np.searchsorted(self._start, u[:, :, 1], side="right")
        obs = np.empty((n_steps, self.n_runs), dtype=np.int64)
        truncated = np.zeros((n_steps, self.n_runs), dtype=bool)
        first = np.empty_like(truncated)
        runs = np.arange(self.n_runs)
        state, elapsed, horizon = self.state, self.elapsed, self.max_episode_steps
        first[0] = self.first
        for t in range(n_steps):  # only the state sequence is sequential (same rules as _advance)
            obs[t] = state
            next_obs = outcome_next[t, state, runs]
            done = next_obs == self.terminal
            if horizon:
                elapsed += 1
                truncated[t] = ~done & (elapsed == horizon)
                done |= truncated[t]
                elapsed[done] = 0
            state = np.where(done, starts[t], next_obs)
            if t + 1 < n_steps:
                first[t + 1] = done
        self.state, self.elapsed, self.first = state, elapsed, done
        steps = np.arange(n_steps)[:, None]
        joint = outcome[steps, obs, runs]
        action, next_obs = self._joint_action[joint], self._joint_next[joint]
        return Block(
            obs=obs,
            action=action,
            reward=self.model.R[obs, action],
            next_obs=next_obs,
            terminated=next_obs == self.terminal,
            truncated=truncated,
            first=first,
            b_prob=self.behaviour[obs, action],
        )


# --------------------------------------------------------------------------------------------------
# The learner: GAC(lambda) and Off-PAC(lambda), vectorised over runs
# --------------------------------------------------------------------------------------------------


class LinearOffPolicyActorCritic:
    """State and one-step update of R linear off-policy actor-critics (module docstring equations).

    ``emphatic=True`` is GAC (F-weighted actor trace), ``False`` Degris' Off-PAC trace. Parameters start at 0.
    Lambdas and step sizes are scalars or per-run arrays shaped to broadcast: lambdas (R,), alpha and alpha_h
    (R, 1), beta (R, 1, ...) over theta's axes; a run's numbers do not depend on the others'.
    """

    def __init__(
        self,
        policy: LinearSoftmaxPolicy | LinearGaussianPolicy,
        n_runs: int,
        n_features: int,
        *,
        gamma: float,
        lam_critic: float | np.ndarray,
        lam_actor: float | np.ndarray,
        alpha: float | np.ndarray,
        beta: float | np.ndarray,
        critic: str = "td",
        alpha_h: float | np.ndarray = 0.0,
        emphatic: bool = True,
        interest: str = "excursion",
    ) -> None:
        self.policy = policy
        self.gamma, self.lam_critic, self.lam_actor = gamma, lam_critic, lam_actor
        self._one_lambda = bool(np.array_equal(lam_critic, lam_actor))
        self.alpha, self.beta, self.alpha_h = alpha, beta, alpha_h
        self.gtd, self.emphatic, self.start_interest = critic == "gtd", emphatic, interest == "start"
        self.w = np.zeros((n_runs, n_features))
        self.h = np.zeros((n_runs, n_features))
        self.theta = np.zeros((n_runs, *policy.param_shape))
        self.e = np.zeros((n_runs, n_features))
        self.F = np.zeros(n_runs)
        self.psi = np.zeros((n_runs, *policy.param_shape))
        self.rho_prev = np.zeros(n_runs)

    def step(self, phi, action, reward, phi_next, first, b_prob) -> tuple[np.ndarray, np.ndarray]:
        """Apply one transition per run (arrays with leading axis R); return the (critic, actor) update
        directions before step sizes. ``phi_next`` is 0 after termination; ``first`` restarts the traces."""
        first = np.asarray(first, dtype=bool)
        return self.update(
            phi,
            action,
            reward,
            phi_next,
            self.gamma * phi_next - phi,
            (~first).astype(np.float64),
            first.astype(np.float64) if self.start_interest else np.ones(len(first)),
            1.0 / b_prob,
        )

    def update(
        self, phi, action, reward, phi_next, td_phi, keep, interest, inv_b
    ) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`step` with its per-step inputs precomputed (the trainer prepares them a block at a time):
        td_phi = gamma phi_next - phi, keep = 0 at an episode's first step else 1, interest i(S_t), inv_b = 1/b."""
        pi_a, score = self.policy.prob_and_score(self.theta, phi, action)
        rho = pi_a * inv_b
        rho_prev = self.rho_prev * keep  # traces restart at an episode's first step
        c_critic = (self.gamma * self.lam_critic) * rho_prev
        c_actor = c_critic if self._one_lambda else (self.gamma * self.lam_actor) * rho_prev

        # traces: e_t = phi_t + c_t e_{t-1}, F_t = i_t + c_t F_{t-1}, psi_t = F_t g_t + c_t psi_{t-1}
        self.e *= c_critic[:, None]
        self.e += phi
        if self.emphatic:
            self.F *= c_actor
            self.F += interest
            score *= self.F[:, None, None]
        self.psi *= c_actor[:, None, None]
        self.psi += score

        # TD error with the critic before this step's update
        delta = reward + np.add.reduce(self.w * td_phi, axis=1)
        rho_delta = rho * delta
        critic_direction = rho_delta[:, None] * self.e
        if self.gtd:
            h_e = np.add.reduce(self.h * self.e, axis=1)
            critic_direction -= (self.gamma * (1.0 - self.lam_critic) * rho * h_e)[:, None] * phi_next
            h_direction = rho_delta[:, None] * self.e - np.add.reduce(self.h * phi, axis=1)[:, None] * phi
            self.h += self.alpha_h * h_direction
        actor_direction = rho_delta[:, None, None] * self.psi

        self.w += self.alpha * critic_direction
        self.theta += self.beta * actor_direction
        self.rho_prev = rho
        return critic_direction, actor_direction


# --------------------------------------------------------------------------------------------------
# Configs and the training loop
# --------------------------------------------------------------------------------------------------


PER_RUN_FIELDS = ("lam", "lam_critic", "lam_actor", "alpha", "alpha_h", "beta")
"""Fields of :class:`GACConfig` / :class:`OffPACConfig` that may differ between the runs of one lockstep batch:
each run takes its own lambdas and step sizes (the corridor's lambda sweep trains as one batch)."""


def batch_key(config, per_run_fields: tuple[str, ...]) -> tuple:
    """Configs with equal keys can share one lockstep batch: the same class and every field but
    ``per_run_fields``."""
    return (type(config), *(getattr(config, f.name) for f in fields(config) if f.name not in per_run_fields))


def train_in_batches(
    pairs,
    per_run_fields: tuple[str, ...],
    config_type: type,
    train: Callable[[list, list[int]], list[RunResult]],
) -> list[RunResult]:
    """Train every ``(config, seed)`` pair, grouped by :func:`batch_key` into lockstep batches
    (``train(configs, seeds)`` per batch), and return the results in the order of ``pairs``."""
    pairs = list(pairs)
    for config, _ in pairs:
        if not isinstance(config, config_type):
            allowed = " or ".join(c.__name__ for c in config_type.__subclasses__())
            raise TypeError(f"run_group takes ({allowed}, seed) pairs, got a {type(config).__name__}")
    seeds = check_seeds([seed for _, seed in pairs])
    groups: dict[tuple, list[int]] = {}
    for i, (config, _) in enumerate(pairs):
        groups.setdefault(batch_key(config, per_run_fields), []).append(i)
    results: list[RunResult | None] = [None] * len(pairs)
    for indices in groups.values():
        trained = train([pairs[i][0] for i in indices], [seeds[i] for i in indices])
        for i, result in zip(indices, trained, strict=True):
            results[i] = result
    return results


def make_tabular_env(
    env_id: str, gamma: float, n_runs: int, behaviour=None, features: str = "model"
) -> TabularBatchEnv:
    """R lockstep copies of a registered tabular env: its exact model, time limit and (default) behaviour table."""
    env = gym.make(env_id, gamma=gamma)
    model = env.unwrapped.model
    behaviour = env.unwrapped.behaviour if behaviour is None else np.array(behaviour, dtype=np.float64)
    phi = np.eye(model.n_states) if features == "one_hot" else None
    return TabularBatchEnv(model, behaviour, n_runs, env.spec.max_episode_steps, phi)


def _validate_common(owner: str, config, behaviour=None) -> None:
    """Fields every config here has; env_id must name a registered tabular pglab env."""
    check_real(owner, "gamma", config.gamma, 0.0, 1.0)
    check_int(owner, "total_timesteps", config.total_timesteps, 1)
    check_int(owner, "trace_every", config.trace_every, 1)
    check_choice(owner, "features", config.features, FEATURES)
    if not isinstance(config.env_id, str) or config.env_id not in gym.registry:
        raise ValueError(f"{owner}.env_id must be a registered gymnasium id, got {config.env_id!r}")
    creator = load_env_creator(gym.spec(config.env_id).entry_point)
    if not (isinstance(creator, type) and issubclass(creator, FiniteMDPEnv)):
        raise ValueError(
            f"{owner}.env_id must name a tabular pglab env (a FiniteMDPEnv), got {config.env_id!r}"
        )
    model = gym.make(config.env_id, gamma=config.gamma).unwrapped.model
    if behaviour is not None:
        if not isinstance(behaviour, tuple):
            raise TypeError(
                f"{owner}.behaviour must be a tuple of tuples or None, got {type(behaviour).__name__}"
            )
        table = check_policy(model, np.array(behaviour, dtype=np.float64), f"{owner}.behaviour")
        if np.any(table <= 0):
            raise ValueError(
                f"{owner}.behaviour must give every action positive probability, got {behaviour}"
            )


def _policy_columns(policy, theta: np.ndarray, phi: np.ndarray, action_names) -> dict[str, np.ndarray]:
    """What a trace records of the target policy at probe features phi (P, K): arrays of shape (R, P)."""
    if policy.discrete:
        probs = policy.probs(theta[:, None], phi[None])
        return {f"pi_{name}": probs[..., i] for i, name in enumerate(action_names)}
    mu, sigma = policy.mean_std(theta[:, None], phi[None])
    return {"mu": mu, "sigma": sigma}


class _Log:
    """Per-run bookkeeping of behaviour episodes, trace snapshots and divergence.

    Behaviour episodes are summarised per block (the ``behaviour`` table), not logged one by one: the runs learn
    off-policy, so these are the behaviour policy's episodes, not the learner's, and at paper scale a run has
    millions of them (the learned policy is in the ``trace`` table). A run's ``episodes`` table is empty.
    """

    def __init__(self, n_runs: int) -> None:
        self.n_runs = n_runs
        self.snapshots: list[dict[str, np.ndarray]] = []
        self.blocks: list[dict[str, np.ndarray | float]] = []
        self.partial_return = np.zeros(n_runs)
        self.partial_length = np.zeros(n_runs, dtype=np.int64)
        self.diverged_at = np.full(n_runs, np.nan)

    def episodes(self, reward: np.ndarray, done: np.ndarray, steps: int, wall: float) -> None:
        """Summarise the behaviour episodes that end in a block of (T, R) rewards and done flags.

        Per run: how many ended, their mean undiscounted return and mean length (NaN if none ended; an episode
        that began in an earlier block counts whole). ``steps`` = behaviour steps by the block's end; ``wall`` =
        seconds since the start when the block was processed.
        """
        n_steps = len(reward)
        totals = np.cumsum(reward, axis=0)
        ended = done.sum(axis=0)
        last = np.where(ended > 0, n_steps - 1 - np.argmax(done[::-1], axis=0), -1)
        runs = np.arange(self.n_runs)
        before_last = np.where(ended > 0, totals[np.maximum(last, 0), runs], 0.0)
        with np.errstate(invalid="ignore", divide="ignore"):
            self.blocks.append(
                {
                    "env_steps": steps,
                    "episodes": ended,
                    "return_mean": np.where(ended > 0, (self.partial_return + before_last) / ended, np.nan),
                    "length_mean": np.where(ended > 0, (self.partial_length + last + 1) / ended, np.nan),
                    "wall_s": wall,
                }
            )
        self.partial_return = np.where(ended > 0, totals[-1] - before_last, self.partial_return + totals[-1])
        self.partial_length = np.where(ended > 0, n_steps - 1 - last, self.partial_length + n_steps)

    def check_finite(self, step: int, *arrays: np.ndarray, seeds: list[int]) -> None:
        """Mark runs whose parameters stopped being finite (they keep their NaN/inf; others are unaffected)."""
        finite = np.all([np.isfinite(a.reshape(self.n_runs, -1)).all(axis=1) for a in arrays], axis=0)
        for r in np.flatnonzero(~finite & np.isnan(self.diverged_at)):
            self.diverged_at[r] = step
            warnings.warn(
                f"run with seed {seeds[r]} diverged (non-finite parameters) by step {step}", stacklevel=3
            )

    def results(self, probe_names, wall_total: float) -> list[RunResult]:
        """One RunResult per run: the ``trace`` and ``behaviour`` tables and summary scalars."""
        steps = np.array([snap["env_steps"] for snap in self.snapshots])
        columns = [name for name in self.snapshots[0] if name != "env_steps"]
        tail = steps >= steps[-1] - TAIL_FRACTION * steps[-1]
        results = []
        for r in range(self.n_runs):
            frames = []
            for p, state in enumerate(probe_names):
                data = {"env_steps": steps, "state": state}
                data.update(
                    {name: np.array([snap[name][r, p] for snap in self.snapshots]) for name in columns}
                )
                frames.append(pd.DataFrame(data))
            trace = pd.concat(frames, ignore_index=True).sort_values(["env_steps", "state"], kind="stable")
            scalars = {"train_wall_s": wall_total, "diverged": float(not np.isnan(self.diverged_at[r]))}
            scalars["diverged_at_step"] = float(self.diverged_at[r])
            for state, rows in trace.groupby("state", sort=False):
                for name in columns:
                    values = rows[name].to_numpy()
                    scalars[f"final_{name}_{state}"] = float(values[-1])
                    scalars[f"tail_{name}_{state}"] = float(values[tail].mean())
            behaviour = pd.DataFrame(
                {
                    name: [
                        block[name] if np.ndim(block[name]) == 0 else block[name][r] for block in self.blocks
                    ]
                    for name in ("env_steps", "episodes", "return_mean", "length_mean", "wall_s")
                }
            )
            tables = {"trace": trace.reset_index(drop=True), "behaviour": behaviour}
            results.append(RunResult(episodes=episodes_frame([], [], []), tables=tables, scalars=scalars))
        return results


def train_actor_critic(
    env: TabularBatchEnv,
    learner: LinearOffPolicyActorCritic,
    total_timesteps: int,
    trace_every: int,
    seeds: list[int],
    progress: bool = False,
) -> list[RunResult]:
    """Train R runs in lockstep on behaviour data, snapshotting the target policy every ``trace_every`` steps.

    ``env`` needs ``reset(u)``, ``collect(n_steps, rngs) -> Block``, ``features(obs)``, ``n_features`` and, for
    the trace, ``probe_features`` (P, K), ``probe_names`` and ``action_names``: :class:`TabularBatchEnv` here;
    a tile-coded Mountain Car / Pendulum adaptor with the same methods plugs in unchanged (a Box action space
    takes a :class:`LinearGaussianPolicy` learner, with ``b_prob`` the behaviour density).
    Random stream of run ``seed``: ``default_rng(seed)`` gives one uniform for the first start state, then per
    block of ``trace_every`` steps the uniforms of :meth:`TabularBatchEnv.collect`.
    """
    rngs = [np.random.default_rng(seed) for seed in seeds]
    env.reset(np.array([rng.random() for rng in rngs]))
    log = _Log(len(seeds))
    start = time.perf_counter()

    def snapshot(step: int) -> None:
        snap = {"env_steps": step}
        snap.update(_policy_columns(learner.policy, learner.theta, env.probe_features, env.action_names))
        snap["v_hat"] = np.add.reduce(learner.w[:, None, :] * env.probe_features[None], axis=-1)
        log.snapshots.append(snap)

    snapshot(0)
    with np.errstate(over="ignore", invalid="ignore"):
        for done_steps in tqdm(
            range(0, total_timesteps, trace_every), disable=not progress, desc="steps / trace_every"
        ):
            block = env.collect(min(trace_every, total_timesteps - done_steps), rngs)
            # inputs that do not depend on the learner, prepared for the whole block (in chunks bounding memory)
            chunk = max(1, _PREPARE_FLOATS // (len(seeds) * env.n_features))
            for lo in range(0, len(block.obs), chunk):
                sl = slice(lo, lo + chunk)
                phi, phi_next = env.features(block.obs[sl]), env.features(block.next_obs[sl])
                td_phi = learner.gamma * phi_next - phi
                keep = (~block.first[sl]).astype(np.float64)
                interest = (
                    block.first[sl].astype(np.float64) if learner.start_interest else np.ones_like(keep)
                )
                inv_b = 1.0 / block.b_prob[sl]
                action, reward = block.action[sl], block.reward[sl]
                for t in range(len(keep)):
                    learner.update(
                        phi[t], action[t], reward[t], phi_next[t], td_phi[t], keep[t], interest[t], inv_b[t]
                    )
            steps = done_steps + len(block.obs)
            log.episodes(block.reward, block.terminated | block.truncated, steps, time.perf_counter() - start)
            log.check_finite(steps, learner.w, learner.theta, seeds=seeds)
            snapshot(steps)
    return log.results(env.probe_names, time.perf_counter() - start)


@dataclass(frozen=True)
class _LinearActorCriticConfig:
    """Fields and training shared by :class:`OffPACConfig` and :class:`GACConfig` (linear softmax policy).

    Defaults: the short corridor with the env's behaviour (uniform; seed 000, example 1) and the step sizes that
    worked in reference §3.7. Subclasses say how the traces are built (``_learner_options``).
    """

    env_id: str = "pglab/ShortCorridor-v0"
    """Registered tabular pglab env (its exact model, behaviour table and time limit are used)."""
    gamma: float = 1.0
    """Discount (Sutton & Barto Ex. 13.1: 1; reference §4.3 suggests 0.9 for theta -> 2 theta)."""
    lam: float = 0.0
    """lambda of the traces."""
    critic: str = "td"
    """``td``: off-policy TD(lambda); ``gtd``: GTD(lambda) with secondary weights h (Degris 2012)."""
    alpha: float = 1e-3
    """Critic step size (reference §3.7)."""
    alpha_h: float | None = None
    """Step size of the GTD secondary weights h; None = alpha (reference §3.7's theta -> 2 theta setting)."""
    beta: float = 3e-5
    """Actor step size (reference §3.7, with 2e7 steps; 3e-4 with 6e5 steps also works for lambda <= 0.8)."""
    total_timesteps: int = 20_000_000
    """Behaviour steps per run (reference §3.7)."""
    trace_every: int = 10_000
    """Steps between snapshots of the target policy and critic (the ``trace`` table)."""
    behaviour: tuple[tuple[float, ...], ...] | None = None
    """Behaviour table b[s][a]; None = the env's own (uniform; b(a0) = 0.25 for the Imani env)."""
    features: str = "model"
    """``model``: the env's features (aliased, as in seed 000); ``one_hot``: tabular features."""

    def __post_init__(self) -> None:
        owner = type(self).__name__
        check_real(owner, "lam", self.lam, 0.0, 1.0)
        check_choice(owner, "critic", self.critic, CRITICS)
        check_real(owner, "alpha", self.alpha, 0.0)
        if self.alpha_h is not None:
            check_real(owner, "alpha_h", self.alpha_h, 0.0)
        check_real(owner, "beta", self.beta, 0.0)
        _validate_common(owner, self, self.behaviour)

    def run_many(self, seeds: list[int], progress: bool = False) -> list[RunResult]:
        """Train one run per seed, all in lockstep; equal to ``[self.run(s) for s in seeds]``."""
        return self.train_batch([self] * len(seeds), seeds, progress)

    def run(self, seed: int, progress: bool = False) -> RunResult:
        """Train one run from scratch."""
        return self.run_many([seed], progress)[0]

    @staticmethod
    def run_group(
        pairs: list[tuple[_LinearActorCriticConfig, int]], progress: bool = False
    ) -> list[RunResult]:
        """Train many ``(config, seed)`` pairs of one config class, a lockstep batch per :func:`batch_key`
        (configs differing only in :data:`PER_RUN_FIELDS`, e.g. a lambda or step-size grid, share one batch);
        the results, in the order of ``pairs``, equal ``[c.run(s) for c, s in pairs]`` number for number."""
        return train_in_batches(
            pairs,
            PER_RUN_FIELDS,
            _LinearActorCriticConfig,
            lambda cs, ss: cs[0].train_batch(cs, ss, progress),
        )

    def train_batch(
        self, configs: list[_LinearActorCriticConfig], seeds: list[int], progress: bool = False
    ) -> list[RunResult]:
        """One lockstep batch: run r is ``configs[r]`` (each of this config's :func:`batch_key`, which supplies
        the env and budget) with ``seeds[r]``, its own lambdas and step sizes."""
        seeds = check_seeds(seeds)
        if len(configs) != len(seeds) or any(
            batch_key(c, PER_RUN_FIELDS) != batch_key(self, PER_RUN_FIELDS) for c in configs
        ):
            raise ValueError(
                f"{type(self).__name__}.train_batch: configs must hold one config per seed ({len(seeds)}), each "
                f"differing from this one at most in {PER_RUN_FIELDS}; got {len(configs)} configs"
            )
        env = make_tabular_env(self.env_id, self.gamma, len(seeds), self.behaviour, self.features)
        policy = LinearSoftmaxPolicy(env.action_space.n, env.n_features)
        options = [c._learner_options() for c in configs]
        per_run = {
            "lam_critic": np.array([o["lam_critic"] for o in options]),
            "lam_actor": np.array([o["lam_actor"] for o in options]),
            "alpha": np.array([c.alpha for c in configs])[:, None],
            "alpha_h": np.array([c.alpha if c.alpha_h is None else c.alpha_h for c in configs])[:, None],
            "beta": np.array([c.beta for c in configs]).reshape(-1, *(1,) * len(policy.param_shape)),
        }
        learner = LinearOffPolicyActorCritic(
            policy,
            len(seeds),
            env.n_features,
            gamma=self.gamma,
            critic=self.critic,
            emphatic=options[0]["emphatic"],
            interest=options[0]["interest"],
            **per_run,
        )
        return train_actor_critic(env, learner, self.total_timesteps, self.trace_every, seeds, progress)


@dataclass(frozen=True)
class OffPACConfig(_LinearActorCriticConfig):
    """Off-PAC(lambda) (Degris, White & Sutton 2012): actor trace without emphasis, one lambda for both traces.

    Default critic: GTD(lambda) as in Degris' Algorithm 1 (the deck's slide is critic="td", lam=0).
    """

    lam: float = 0.0
    """lambda of critic and actor traces (seed 000's Off-PAC is lambda = 0)."""
    critic: str = "gtd"
    """``gtd``: GTD(lambda) (Degris 2012); ``td``: plain off-policy TD(lambda) (the deck's slide)."""

    def _learner_options(self) -> dict:
        return {"lam_critic": self.lam, "lam_actor": self.lam, "emphatic": False, "interest": "excursion"}


@dataclass(frozen=True)
class GACConfig(_LinearActorCriticConfig):
    """Gradient actor-critic GAC(lambda) (seed 000; equations: reference §3.3).

    Defaults: plain TD(lambda) critic as on the deck's slide and lambda = 0.9 (the deck's "lambda = 1 - epsilon";
    reference §3.7: lambda = 1 is unstable online).
    """

    lam: float = 0.9
    """lambda shared by all traces unless lam_critic / lam_actor are given (deck: lambda = 1 - epsilon)."""
    critic: str = "td"
    """``td``: off-policy TD(lambda) as on the deck; ``gtd``: gradient-corrected GTD(lambda) (reference §3.3)."""
    lam_critic: float | None = None
    """lambda of the critic trace e (ablations); None = lam."""
    lam_actor: float | None = None
    """lambda of the emphasis F and actor trace psi (ablations); None = lam."""
    interest: str = "excursion"
    """``excursion``: i = 1 (maximises J_b, the deck's objective); ``start``: i = 1 at episode starts only."""

    def __post_init__(self) -> None:
        super().__post_init__()
        owner = type(self).__name__
        for name in ("lam_critic", "lam_actor"):
            if getattr(self, name) is not None:
                check_real(owner, name, getattr(self, name), 0.0, 1.0)
        check_choice(owner, "interest", self.interest, INTERESTS)

    def _learner_options(self) -> dict:
        return {
            "lam_critic": self.lam if self.lam_critic is None else self.lam_critic,
            "lam_actor": self.lam if self.lam_actor is None else self.lam_actor,
            "emphatic": True,
            "interest": self.interest,
        }


# --------------------------------------------------------------------------------------------------
# Q-learning (linear, epsilon-greedy), vectorised over runs
# --------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class QLearningConfig:
    """Linear Q-learning with epsilon-greedy behaviour, Q(s, a) = w_a . phi(s) (seed 000's value-based background).

    On the short corridor's shared feature the greedy policy is the same in every cell, so Q-learning can only
    express Pr(right) in {0, 1} (epsilon-greedy: {eps/2, 1 - eps/2}), never the stochastic optimum.
    """

    env_id: str = "pglab/ShortCorridor-v0"
    """Registered tabular pglab env."""
    gamma: float = 1.0
    """Discount (Sutton & Barto Ex. 13.1)."""
    alpha: float = 0.01
    """Step size (not given by the deck; a common tabular choice)."""
    epsilon: float = 0.1
    """Exploration rate of the behaviour policy (reference §4.2's epsilon-greedy values use 0.1)."""
    total_timesteps: int = 200_000
    """Steps per run."""
    trace_every: int = 1_000
    """Steps between snapshots of Q and the policies (the ``trace`` table)."""
    features: str = "model"
    """``model``: the env's (aliased) features; ``one_hot``: tabular features."""

    def __post_init__(self) -> None:
        owner = type(self).__name__
        check_real(owner, "alpha", self.alpha, 0.0)
        check_real(owner, "epsilon", self.epsilon, 0.0, 1.0)
        _validate_common(owner, self)

    def run_many(self, seeds: list[int], progress: bool = False) -> list[RunResult]:
        """Train one run per seed in lockstep; equal to ``[self.run(s) for s in seeds]``."""
        seeds = check_seeds(seeds)
        n_runs = len(seeds)
        env = make_tabular_env(self.env_id, self.gamma, n_runs, features=self.features)
        n_actions = env.action_space.n
        rngs = [np.random.default_rng(seed) for seed in seeds]
        env.reset(np.array([rng.random() for rng in rngs]))
        w = np.zeros((n_runs, n_actions, env.n_features))
        log = _Log(n_runs)
        start = time.perf_counter()

        def epsilon_greedy(q: np.ndarray) -> np.ndarray:
            """pi(a) of the epsilon-greedy policy with ties split evenly, for q of shape (..., n_actions)."""
            greedy = (q == q.max(axis=-1, keepdims=True)).astype(np.float64)
            greedy /= greedy.sum(axis=-1, keepdims=True)
            return (1.0 - self.epsilon) * greedy + self.epsilon / n_actions

        def snapshot(step: int) -> None:
            q = np.sum(w[:, None] * env.probe_features[None, :, None, :], axis=-1)  # (R, P, A)
            snap = {"env_steps": step}
            for i, name in enumerate(env.action_names):
                snap[f"q_{name}"] = q[..., i]
                snap[f"pi_{name}"] = epsilon_greedy(q)[..., i]
            log.snapshots.append(snap)

        snapshot(0)
        rows = np.arange(n_runs)
        with np.errstate(over="ignore", invalid="ignore"):
            for done_steps in tqdm(range(0, self.total_timesteps, self.trace_every), disable=not progress):
                n_steps = min(self.trace_every, self.total_timesteps - done_steps)
                u = np.stack([rng.random((n_steps, 3)) for rng in rngs], axis=1)
                rewards, dones = np.empty((n_steps, n_runs)), np.empty((n_steps, n_runs), dtype=bool)
                for t in range(n_steps):
                    phi = env.features(env.state)
                    q = np.sum(w * phi[:, None, :], axis=-1)
                    action = _categorical(_cumulative(epsilon_greedy(q)), u[t, :, 0])
                    next_obs, reward, terminated, truncated = env.step(action, u[t, :, 1], u[t, :, 2])
                    phi_next = env.features(next_obs)
                    target = reward + self.gamma * np.max(np.sum(w * phi_next[:, None, :], axis=-1), axis=-1)
                    w[rows, action] += (self.alpha * (target - q[rows, action]))[:, None] * phi
                    rewards[t], dones[t] = reward, terminated | truncated
                steps = done_steps + n_steps
                log.episodes(rewards, dones, steps, time.perf_counter() - start)
                log.check_finite(steps, w, seeds=seeds)
                snapshot(steps)
        return log.results(env.probe_names, time.perf_counter() - start)

    def run(self, seed: int, progress: bool = False) -> RunResult:
        """Train one run from scratch."""
        return self.run_many([seed], progress)[0]
