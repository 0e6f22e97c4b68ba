"""Off-PAC and GAC(lambda) learning from uniform-random behaviour on tile-coded Mountain Car and Pendulum
(seed 000, examples 3 and 4; reference ``offpolicy_actor_critic.md`` §4.5-4.6, figures F5 and F6).

The learner is :class:`pglab.algos.offpolicy.tabular.LinearOffPolicyActorCritic` (its docstring has the update
equations; :meth:`~_OffPolicyControlConfig.make_learner` builds it, the dense reference). Training runs its fast
equal for binary features, :class:`pglab.algos.offpolicy.sparse.SparseOffPolicyActorCritic`: compiled, gathers
on the n_active feature indices, from one episode end to the next in one call, equal to the dense update to
rounding (tested step by step, 1e-12 relative); ``benchmarks/offpolicy_control_throughput.py`` measures the two.
This module supplies behaviour data, features and the evaluation protocol:

- **Behaviour.** Uniform random and independent of the learner: Mountain Car b(a|s) = 1/3 (rho = 3 pi(a|s)),
  Pendulum b = U[-2, 2] with density 1/4 (rho = 4 N(a; mu, sigma^2), the unclipped density at the torque
  actually sent). Environments are the batched twins of gymnasium's MountainCar-v0 / Pendulum-v1
  (:mod:`pglab.envs.classic_batched`). Behaviour episodes are truncated at a cap, and truncation bootstraps.
- **Features.** Tiles of the (clipped) state from :mod:`pglab.envs.tiles` plus a bias unit, binary (the trainer
  uses their indices, :meth:`TileFeatureMap.indices`; ``TileFeatureMap(obs)`` gives the dense features).
  Every tile a state can reach gets its index before learning (:class:`TileFeatureMap`), so indices do
  not depend on the order states are visited. The step sizes are divided by the number of active features
  (num_tilings + 1): reference §6 pitfall 12.
- **Evaluation.** After every ``eval_every`` behaviour episodes (and before the first) the *target* policy is
  rolled out with learning frozen (nothing of the learner is written), sampling actions from pi, with its own
  random stream, seeded by ``(eval_seed(seed), behaviour episode)`` (:func:`pglab.seeding.eval_seed`), so
  it does not depend on how often one evaluates. Results go to ``RunResult.tables["eval"]``.

Runs are trained in lockstep: ``run_many(seeds)`` trains the seeds of one config as one batch, and ``run_group``
(:func:`run_batched`, what :func:`pglab.sweep.run_sweep` calls with all the (config, seed) pairs of a task) batches
many configs: those with equal :func:`batch_key`, which differ at most in their step sizes alpha, beta and alpha_h
(:data:`PER_RUN_FIELDS`), share one batch, each run with its own step sizes, so a whole step-size grid trains as
one batch; configs that differ in any other field (algorithm, lam, critic, episodes, ...) are trained one batch
after another. Run ``seed`` draws its behaviour actions and start states from two streams spawned from
``SeedSequence(seed)``, a block of steps at a time, and the learner's arithmetic is row by row, so a run's numbers
do not depend on its batch: ``run_group(pairs)`` equals ``[c.run(s) for c, s in pairs]`` number for number.
Runs whose parameters stop being finite get NaN evaluations and ``scalars["diverged"] = 1``; the other runs of
their batch go on as if alone.
"""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
import pandas as pd
from tqdm.auto import tqdm

from pglab.algos.offpolicy.sparse import SparseOffPolicyActorCritic
from pglab.algos.offpolicy.tabular import CRITICS, LinearOffPolicyActorCritic, train_in_batches
from pglab.algos.offpolicy.tabular import batch_key as lockstep_key
from pglab.envs.classic_batched import BatchedMountainCar, BatchedPendulum
from pglab.envs.tiles import TileCoder, mountain_car_coder, pendulum_coder, pendulum_state
from pglab.policies import LinearGaussianPolicy, LinearSoftmaxPolicy
from pglab.results import RunResult, episodes_frame
from pglab.seeding import eval_seed
from pglab.validation import check_choice, check_int, check_real, check_seeds

ALGORITHMS = ("offpac", "gac")
BLOCK_STEPS = 1_000
"""Behaviour steps simulated (and tile-coded) at once before the learner walks through them."""
PER_RUN_FIELDS = ("alpha", "beta", "alpha_h")
"""Config fields that may differ between the runs of one lockstep batch: each run takes its own step sizes."""


# --------------------------------------------------------------------------------------------------
# Features
# --------------------------------------------------------------------------------------------------


class TileFeatureMap:
    """Dense binary features: the tiles of ``to_state(obs)`` under ``coder`` plus an always-on bias unit.

    At construction every quantisation cell of the coder's box (``q_i = floor(f_i * num_tilings)`` in
    ``0 .. tiles_i * num_tilings``) is coded once, in a fixed order, so every reachable tile has its IHT index
    before learning and the indices never depend on the trajectory. The cells' active tiles are kept in a
    table, and a state's tiles are looked up from its cell (the coder's own quantisation, states clipped into
    the box; a wrapped angle from ``atan2`` is always inside it), which equals ``coder.indices_batch`` (tested)
    at a fraction of its per-call cost. The coder's IHT must hold every tile (``num_tilings * (tiles + 1) **
    n_dims`` always suffices).
    """

    def __init__(self, coder: TileCoder, to_state: Callable[[np.ndarray], np.ndarray]) -> None:
        if coder.bias:
            raise ValueError("TileFeatureMap adds its own bias unit; pass a coder built with bias=False")
        self.coder, self.to_state = coder, to_state
        self._low, self._high = np.array(coder.low), np.array(coder.high)
        self._width, self._tiles = self._high - self._low, np.array(coder.tiles, dtype=np.float64)
        # q takes the values 0 .. tiles * num_tilings on each dimension: one grid point per value
        self._cells = np.array(coder.tiles) * coder.num_tilings + 1
        axes = [
            np.append(low + (np.arange(cells - 1) + 0.5) / (cells - 1) * (high - low), high)
            for low, high, cells in zip(coder.low, coder.high, self._cells.tolist(), strict=True)
        ]
        grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, coder.n_dims)
        self._table = coder.indices_batch(grid)  # row = the cell's flat index (C order over the grid)
        if coder.iht.overfull_count:
            raise ValueError(
                f"TileFeatureMap: the coder's IHT (size {coder.iht.size}) cannot hold every tile"
            )
        if not np.array_equal(self._cell(grid), np.arange(len(grid))):
            raise RuntimeError("TileFeatureMap: the grid does not visit every quantisation cell once")
        self.n_tiles = coder.iht.count()
        self.n_features = self.n_tiles + 1
        self.n_active = coder.num_tilings + 1

    def _cell(self, states: np.ndarray) -> np.ndarray:
        """Flat cell index of states (N, n_dims), with TileCoder.indices_batch's float operations."""
        states = np.clip(np.asarray(states, dtype=np.float64), self._low, self._high)
        q = np.floor((states - self._low) / self._width * self._tiles * self.coder.num_tilings)
        return np.ravel_multi_index(q.astype(np.int64).T, tuple(self._cells.tolist()))

    def active(self, obs: np.ndarray) -> np.ndarray:
        """Active tile indices of observations ``(N, obs_dim)``: ``(N, num_tilings)`` (bias not included)."""
        states = self.to_state(obs)
        if not np.isfinite(states).all():
            raise ValueError("TileFeatureMap: observations must be finite")
        return self._table[self._cell(states)]

    def indices(self, obs: np.ndarray) -> np.ndarray:
        """Indices of the active features of observations ``(N, obs_dim)``, the bias unit's last: ``(N, n_active)``,
        distinct in each row (each tiling has its own tiles)."""
        active = self.active(obs)
        return np.concatenate([active, np.full((len(active), 1), self.n_tiles, dtype=active.dtype)], axis=1)

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        """Features of observations ``(N, obs_dim)``: float64 array ``(N, n_features)``."""
        active = self.indices(obs)
        out = np.zeros((len(active), self.n_features))
        out[np.arange(len(active))[:, None], active] = 1.0
        return out


def mountain_car_features(num_tilings: int, tiles: int) -> TileFeatureMap:
    """Tiles of MountainCar-v0's (position, velocity) (:func:`pglab.envs.tiles.mountain_car_coder`) + bias."""
    coder = mountain_car_coder(num_tilings, tiles, iht_size=num_tilings * (tiles + 1) ** 2, bias=False)
    return TileFeatureMap(coder, np.asarray)


def pendulum_features(num_tilings: int, tiles: int) -> TileFeatureMap:
    """Tiles of Pendulum-v1's (angle wrapped, angular velocity) (:func:`pglab.envs.tiles.pendulum_coder`) + bias."""
    coder = pendulum_coder(num_tilings, tiles, iht_size=num_tilings * (tiles + 1) ** 2, bias=False)
    return TileFeatureMap(coder, pendulum_state)


# --------------------------------------------------------------------------------------------------
# Configs and the training loop
# --------------------------------------------------------------------------------------------------


@dataclass
class Trained:
    """What :meth:`MountainCarOffPolicyConfig.train` and ``train_batch`` (and Pendulum's) return; arrays have one
    row per run."""

    results: list[RunResult]
    w: np.ndarray
    """Critic weights at the end of each run's budget, shape (R, n_features)."""
    theta: np.ndarray
    """Actor parameters at the end of each run's budget, shape (R, *policy.param_shape)."""
    policy: LinearSoftmaxPolicy | LinearGaussianPolicy
    features: TileFeatureMap


class _Runs:
    """Per-run bookkeeping of a lockstep training: behaviour episodes finished, logs, frozen evaluations of the
    target policy, divergence and the parameters at the end of each run's budget."""

    def __init__(self, config, seeds: list[int], learner, features, start: float) -> None:
        n_runs = len(seeds)
        self.config, self.seeds, self.learner, self.features, self.start = (
            config,
            seeds,
            learner,
            features,
            start,
        )
        self.finished = np.zeros(n_runs, dtype=np.int64)  # behaviour episodes finished per run
        self.steps_done = np.zeros(n_runs, dtype=np.int64)  # behaviour steps of those episodes
        self.episode_return, self.episode_length = np.zeros(n_runs), np.zeros(n_runs, dtype=np.int64)
        self.returns, self.lengths, self.walls, self.evals = ([[] for _ in seeds] for _ in range(4))
        self.diverged = np.zeros(n_runs, dtype=bool)
        self.final_w, self.final_theta = np.zeros_like(learner.w), np.zeros_like(learner.theta)

    def evaluate(self, r: int) -> None:
        """Frozen evaluation of run r's target policy (it only reads learner.theta[r]). Its random stream
        depends on the run and the behaviour episode only, not on earlier evaluations."""
        config, theta, episode = self.config, self.learner.theta[r], int(self.finished[r])
        if np.isfinite(theta).all():
            rng = np.random.default_rng([eval_seed(self.seeds[r]), episode])
            row = config.evaluate(self.features, self.learner.policy, theta, rng)
        else:
            if not self.diverged[r]:
                warnings.warn(f"run with seed {self.seeds[r]} diverged by episode {episode}", stacklevel=4)
            self.diverged[r] = True
            row = dict.fromkeys(config.evaluate_columns, math.nan)
        self.evals[r].append({"behaviour_episode": episode, "env_steps": int(self.steps_done[r]), **row})

    def episode_ended(self, r: int) -> None:
        """Log run r's finished behaviour episode; evaluate every eval_every; keep its parameters at the end."""
        self.returns[r].append(float(self.episode_return[r]))
        self.lengths[r].append(int(self.episode_length[r]))
        self.walls[r].append(time.perf_counter() - self.start)
        self.finished[r] += 1
        self.steps_done[r] += self.episode_length[r]
        if self.finished[r] % self.config.eval_every == 0:
            self.evaluate(r)
        if self.finished[r] == self.config.episodes:  # the run is over; the others go on
            self.final_w[r], self.final_theta[r] = self.learner.w[r], self.learner.theta[r]

    def final(self, r: int) -> tuple[np.ndarray, np.ndarray]:
        return self.final_w[r], self.final_theta[r]


@dataclass(frozen=True)
class _OffPolicyControlConfig:
    """Fields and training shared by the Mountain Car and Pendulum configs (defaults: see each field).

    A task (subclass) supplies ``behaviour_cap`` (steps after which a behaviour episode is truncated),
    ``evaluate_columns`` (the columns of its ``eval`` table after behaviour_episode and env_steps) and the
    methods below that raise NotImplementedError.
    """

    evaluate_columns: ClassVar[tuple[str, ...]] = ()

    algorithm: str = "gac"
    """``gac``: GAC(lambda) (emphasis-weighted actor trace, reference §3.3); ``offpac``: Degris et al.'s
    Off-PAC(lambda) (no emphasis). At lam = 0 the two coincide (the deck's Off-PAC)."""
    lam: float = 0.9
    """lambda of the critic trace e and the actor traces F, psi (deck: lambda = 1 - epsilon)."""
    gamma: float = 0.99
    """Discount (the deck gives none; 0.99 as in the JMLR replication of Off-PAC, reference §4.5)."""
    critic: str = "td"
    """``td``: off-policy TD(lambda) as on the deck's slide; ``gtd``: GTD(lambda) (Degris 2012)."""
    alpha: float = 0.01
    """Critic step size before division by the active features (RECON: the Mountain Car sweep's choice for
    GAC(0.9), :data:`MOUNTAIN_CAR_STEP_SIZES`)."""
    alpha_h: float | None = None
    """GTD secondary step size before division by the active features; None = alpha / 100."""
    beta: float = 0.001
    """Actor step size before division by the active features (RECON, as alpha)."""
    num_tilings: int = 8
    """Tilings of the tile coder (Sutton & Barto's Mountain Car coder, reference continuous_control.md §3.2)."""
    tiles: int = 8
    """Tiles per dimension and tiling (8 x 8, as num_tilings)."""
    episodes: int = 1_000
    """Behaviour episodes per run (a multiple of eval_every)."""
    eval_every: int = 100
    """Behaviour episodes between evaluations of the target policy (seed 000: every 100 episodes)."""
    eval_episodes: int = 5
    """Target-policy episodes per evaluation (reference §4.5: 5)."""

    def __post_init__(self) -> None:
        owner = type(self).__name__
        check_choice(owner, "algorithm", self.algorithm, ALGORITHMS)
        check_real(owner, "lam", self.lam, 0.0, 1.0)
        check_real(owner, "gamma", self.gamma, 0.0, 1.0)
        check_choice(owner, "critic", self.critic, CRITICS)
        for name in ("alpha", "beta") + (("alpha_h",) if self.alpha_h is not None else ()):
            check_real(owner, name, getattr(self, name), 0.0)
        for name in ("num_tilings", "tiles", "episodes", "eval_every", "eval_episodes"):
            check_int(owner, name, getattr(self, name), 1)
        if self.episodes % self.eval_every:
            raise ValueError(
                f"{owner}.episodes must be a multiple of eval_every={self.eval_every}, got {self.episodes}"
            )

    # --- what a task supplies -------------------------------------------------------------------
    def features(self) -> TileFeatureMap:
        raise NotImplementedError

    def make_policy(self, n_features: int) -> LinearSoftmaxPolicy | LinearGaussianPolicy:
        raise NotImplementedError

    def make_env(self, n_envs: int, max_episode_steps: int | None) -> BatchedMountainCar | BatchedPendulum:
        raise NotImplementedError

    def behaviour(self, rng: np.random.Generator, n_steps: int) -> tuple[np.ndarray, float]:
        """``n_steps`` behaviour actions of one run and their probability (density) under b."""
        raise NotImplementedError

    def evaluate(self, features, policy, theta: np.ndarray, rng: np.random.Generator) -> dict[str, float]:
        """One frozen evaluation of the target policy with parameters ``theta`` (one run)."""
        raise NotImplementedError

    # --- shared ---------------------------------------------------------------------------------
    def scaled_step_sizes(self, features: TileFeatureMap) -> tuple[float, float, float]:
        """(alpha, beta, alpha_h) divided by the number of active features (reference §6 pitfall 12)."""
        scale = 1.0 / features.n_active
        alpha_h = self.alpha / 100 if self.alpha_h is None else self.alpha_h
        return self.alpha * scale, self.beta * scale, alpha_h * scale

    def make_learner(
        self,
        n_runs: int,
        features: TileFeatureMap,
        runs: Sequence[_OffPolicyControlConfig] | None = None,
    ) -> LinearOffPolicyActorCritic:
        """The dense reference learner of ``n_runs`` runs, step sizes divided by the number of active features
        (:meth:`scaled_step_sizes`). With ``runs`` (one config per run, each of this config's :func:`batch_key`),
        run r takes the step sizes of ``runs[r]``, as arrays shaped to broadcast over a run's rows: alpha and
        alpha_h (R, 1), beta (R, 1, 1). :meth:`train` runs its fast equal,
        ``SparseOffPolicyActorCritic(make_learner(...))``."""
        if runs is None:
            alpha, beta, alpha_h = self.scaled_step_sizes(features)
        else:
            if len(runs) != n_runs or any(batch_key(c) != batch_key(self) for c in runs):
                raise ValueError(
                    f"{type(self).__name__}.make_learner: runs must hold n_runs={n_runs} configs that differ from "
                    f"this one at most in {PER_RUN_FIELDS}, got {len(runs)} configs"
                )
            alpha, beta, alpha_h = np.array([c.scaled_step_sizes(features) for c in runs]).T
            alpha, beta, alpha_h = alpha[:, None], beta[:, None, None], alpha_h[:, None]
        return LinearOffPolicyActorCritic(
            self.make_policy(features.n_features),
            n_runs,
            features.n_features,
            gamma=self.gamma,
            lam_critic=self.lam,
            lam_actor=self.lam,
            alpha=alpha,
            beta=beta,
            critic=self.critic,
            alpha_h=alpha_h,
            emphatic=self.algorithm == "gac",
            interest="excursion",
        )

    def run_many(self, seeds: list[int], progress: bool = False) -> list[RunResult]:
        """Train one run per seed, all in lockstep; equal to ``[self.run(s) for s in seeds]``."""
        return self.train(seeds, progress).results

    @staticmethod
    def run_group(
        pairs: list[tuple[_OffPolicyControlConfig, int]], progress: bool = False
    ) -> list[RunResult]:
        """Train many ``(config, seed)`` pairs, a lockstep batch per :func:`batch_key` (see :func:`run_batched`)."""
        return run_batched(pairs, progress=progress)

    def train(self, seeds: list[int], progress: bool = False) -> Trained:
        """:meth:`run_many`, also returning every run's parameters at the end of its budget (e.g. to draw the
        learned critic or policy over the state space)."""
        seeds = check_seeds(seeds)
        return self.train_batch([self] * len(seeds), seeds, progress)

    def train_batch(
        self, configs: Sequence[_OffPolicyControlConfig], seeds: list[int], progress: bool = False
    ) -> Trained:
        """Train run r with ``configs[r]``'s step sizes and ``seeds[r]``, all in lockstep; every config must have
        this config's :func:`batch_key` (this config supplies everything but the step sizes)."""
        seeds = check_seeds(seeds)
        n_runs = len(seeds)
        features = self.features()
        learner = SparseOffPolicyActorCritic(self.make_learner(n_runs, features, configs))
        env = self.make_env(n_runs, self.behaviour_cap)
        streams = [np.random.SeedSequence(seed).spawn(2) for seed in seeds]
        start_rngs = [np.random.default_rng(s[0]) for s in streams]
        action_rngs = [np.random.default_rng(s[1]) for s in streams]
        runs = _Runs(self, seeds, learner, features, time.perf_counter())
        for r in range(n_runs):
            runs.evaluate(r)
        bar = tqdm(total=self.episodes, disable=not progress, desc="behaviour episodes")
        obs, first = env.reset(start_rngs), np.ones(n_runs, dtype=bool)
        with np.errstate(over="ignore", invalid="ignore"):
            while (runs.finished < self.episodes).any():
                block, obs, first = self._behaviour_block(env, obs, first, start_rngs, action_rngs, features)
                self._learn_block(learner, block, runs)
                bar.update(int(runs.finished.min()) - bar.n)
        bar.close()
        wall = time.perf_counter() - runs.start
        results = [
            self._result(runs.returns[r], runs.lengths[r], runs.walls[r], runs.evals[r], wall, *runs.final(r))
            for r in range(n_runs)
        ]
        return Trained(results, runs.final_w, runs.final_theta, learner.policy, features)

    def _behaviour_block(
        self, env, obs, first, start_rngs, action_rngs, features
    ) -> tuple[dict, object, object]:
        """1. A block of behaviour data (it does not depend on the learner), tile-coded at once. Returns the block
        (observations, actions, behaviour probabilities, rewards, ends, and the active feature indices ``active``
        and ``active_next`` of S_t and S_{t+1}, shape (T, R, n_active); ``live`` = 0 where S_{t+1} is terminal,
        phi(terminal) = 0, while truncation bootstraps) and the envs' observation and first-step flags after it."""
        draws = [self.behaviour(rng, BLOCK_STEPS) for rng in action_rngs]
        keys = ("obs", "next_obs", "reward", "terminated", "done", "first")
        steps = {key: [] for key in keys}
        actions = np.stack([a for a, _ in draws], axis=1)
        for t in range(BLOCK_STEPS):
            next_obs, reward, terminated, truncated = env.step(actions[t])
            done = terminated | truncated
            for key, value in zip(keys, (obs, next_obs, reward, terminated, done, first), strict=True):
                steps[key].append(value)
            obs = env.reset(start_rngs, done) if done.any() else next_obs
            first = done
        block = {key: np.array(value) for key, value in steps.items()}
        block["actions"], block["b_prob"] = actions, np.array([p for _, p in draws])
        for key, source in (("active", "obs"), ("active_next", "next_obs")):
            flat = block[source].reshape(-1, block[source].shape[-1])
            block[key] = features.indices(flat).reshape(BLOCK_STEPS, len(action_rngs), features.n_active)
        block["live"] = (~block["terminated"]).astype(np.float64)
        return block, obs, first

    def _learn_block(self, learner: SparseOffPolicyActorCritic, block: dict, runs: _Runs) -> None:
        """2. Learn from a block, compiled from one episode end (of any run) to the next; a run is evaluated when it
        completes eval_every episodes, with its parameters after the step that ended the episode. A run's return
        is its own running sum over the block (``cumsum`` per run), so it does not depend on the other runs' ends."""
        inputs, done_at = learner.block_inputs(block), block["done"]
        cumulative = np.cumsum(block["reward"], axis=0)
        since, last_end = np.zeros(len(runs.seeds)), np.full(len(runs.seeds), -1)  # at each run's last end
        stops = (np.flatnonzero(done_at.any(axis=1)) + 1).tolist()  # after each step that ends an episode
        start = 0
        for stop in stops:
            learner.learn(inputs, start, stop)
            start, t, done = stop, stop - 1, done_at[stop - 1]
            runs.episode_return[done] += cumulative[t, done] - since[done]
            runs.episode_length[done] += t - last_end[done]
            for r in np.flatnonzero(done & (runs.finished < self.episodes)).tolist():
                runs.episode_ended(r)
            runs.episode_return[done], runs.episode_length[done] = 0.0, 0
            since[done], last_end[done] = cumulative[t, done], t
            if (runs.finished >= self.episodes).all():
                return
        learner.learn(inputs, start, BLOCK_STEPS)
        runs.episode_return += cumulative[-1] - since
        runs.episode_length += BLOCK_STEPS - 1 - last_end

    def _result(
        self, returns, lengths, walls, evals, wall: float, w: np.ndarray, theta: np.ndarray
    ) -> RunResult:
        episodes = episodes_frame(returns, lengths, walls)
        table = pd.DataFrame(evals)
        scalars = {"train_wall_s": wall, "diverged": float(table[self.evaluate_columns[0]].isna().any())}
        # a critic far beyond the return scale (|V| <= max|r| / (1 - gamma)) has diverged without overflowing yet
        scalars["final_max_abs_w"], scalars["final_max_abs_theta"] = (
            float(np.abs(w).max()),
            float(np.abs(theta).max()),
        )
        for name in self.evaluate_columns:
            values = table[name].to_numpy()
            scalars[f"final_{name}"] = float(values[-1])
            scalars[f"mean_{name}"] = float(values[1:].mean())  # over the evaluations after learning started
        scalars.update(self.behaviour_scalars(episodes))
        return RunResult(episodes=episodes, tables={"eval": table}, scalars=scalars)

    def behaviour_scalars(self, episodes: pd.DataFrame) -> dict[str, float]:
        return {}

    def run(self, seed: int, progress: bool = False) -> RunResult:
        """Train one run from scratch."""
        return self.run_many([seed], progress)[0]


def batch_key(config: _OffPolicyControlConfig) -> tuple:
    """Configs with equal keys share one lockstep batch: the same class and every field but :data:`PER_RUN_FIELDS`."""
    return lockstep_key(config, PER_RUN_FIELDS)


def run_batched(pairs: list[tuple[_OffPolicyControlConfig, int]], progress: bool = False) -> list[RunResult]:
    """Train every ``(config, seed)`` pair and return the results in the order of ``pairs``: the pairs are grouped
    by :func:`batch_key` and each group is trained as one lockstep batch (``train_batch``), one group after
    another. Each result equals ``config.run(seed)`` number for number."""
    return train_in_batches(
        pairs,
        PER_RUN_FIELDS,
        _OffPolicyControlConfig,
        lambda configs, seeds: configs[0].train_batch(configs, seeds, progress).results,
    )


@dataclass(frozen=True)
class MountainCarOffPolicyConfig(_OffPolicyControlConfig):
    """Off-PAC / GAC(lambda) on MountainCar-v0 from uniform-random behaviour (seed 000, example 3; figure F5).

    ``eval`` table: behaviour_episode, env_steps, eval_steps_to_goal (mean over the evaluation episodes, a
    failure counted as eval_max_steps), eval_return (mean undiscounted return), failures (episodes that did not
    reach the goal). Step sizes: RECON (the deck gives none), per variant in :data:`MOUNTAIN_CAR_STEP_SIZES`.
    """

    behaviour_cap: int = 5_000
    """Steps after which a behaviour episode is truncated (seed 000: uniform random needs > 5000 steps)."""
    eval_max_steps: int = 1_000
    """Cap of an evaluation episode (reference §4.5: evaluation runs of <= 1000 steps)."""

    evaluate_columns: ClassVar[tuple[str, ...]] = ("eval_steps_to_goal", "eval_return", "failures")

    def __post_init__(self) -> None:
        super().__post_init__()
        for name in ("behaviour_cap", "eval_max_steps"):
            check_int(type(self).__name__, name, getattr(self, name), 1)

    def features(self) -> TileFeatureMap:
        return mountain_car_features(self.num_tilings, self.tiles)

    def make_policy(self, n_features: int) -> LinearSoftmaxPolicy:
        return LinearSoftmaxPolicy(3, n_features)

    def make_env(self, n_envs: int, max_episode_steps: int | None) -> BatchedMountainCar:
        return BatchedMountainCar(n_envs, max_episode_steps)

    def behaviour(self, rng: np.random.Generator, n_steps: int) -> tuple[np.ndarray, float]:
        return rng.integers(0, 3, n_steps), 1.0 / 3.0

    def evaluate(self, features, policy, theta, rng) -> dict[str, float]:
        env = BatchedMountainCar(self.eval_episodes)
        obs = env.reset([rng] * self.eval_episodes)
        running = np.ones(self.eval_episodes, dtype=bool)
        steps = np.zeros(self.eval_episodes, dtype=np.int64)
        for _ in range(self.eval_max_steps):
            obs, _, terminated, _ = env.step(policy.sample(theta, features(obs), rng))
            steps += running
            running &= ~terminated
            if not running.any():
                break
        return {
            "eval_steps_to_goal": float(steps.mean()),
            "eval_return": -float(steps.mean()),
            "failures": float(running.sum()),
        }

    def behaviour_scalars(self, episodes: pd.DataFrame) -> dict[str, float]:
        return {"behaviour_goal_rate": float((episodes["length"] < self.behaviour_cap).mean())}


@dataclass(frozen=True)
class PendulumOffPolicyConfig(_OffPolicyControlConfig):
    """Off-PAC / GAC(lambda) with a linear Gaussian actor on Pendulum-v1 from uniform torques (seed 000,
    example 4; figure F6). mu = theta_mu . phi, sigma = exp(theta_sigma . phi) on tiles of (angle, velocity).

    ``eval`` table: behaviour_episode, env_steps, eval_return (mean return of the evaluation episodes of
    episode_steps steps, torques sampled from pi and clipped to [-2, 2] by the env).
    """

    lam: float = 0.5
    """lambda of all traces (RECON; GAC(0.9) collapsed or did not learn at the two step sizes tried)."""
    gamma: float = 0.9
    """Discount (the deck gives none; RECON: at 0.99 no step size tried learned, sigma grew or the critic diverged)."""
    alpha: float = 0.05
    """Critic step size before division by the active features (RECON, :data:`PENDULUM_STEP_SIZES`)."""
    beta: float = 0.0003
    """Actor step size before division by the active features (RECON, :data:`PENDULUM_STEP_SIZES`)."""
    episodes: int = 2_000
    """Behaviour episodes (of episode_steps steps) per run."""
    episode_steps: int = 200
    """Length of behaviour and evaluation episodes (Pendulum-v1's time limit; truncation bootstraps)."""

    evaluate_columns: ClassVar[tuple[str, ...]] = ("eval_return",)

    def __post_init__(self) -> None:
        super().__post_init__()
        check_int(type(self).__name__, "episode_steps", self.episode_steps, 1)

    @property
    def behaviour_cap(self) -> int:
        return self.episode_steps

    def features(self) -> TileFeatureMap:
        return pendulum_features(self.num_tilings, self.tiles)

    def make_policy(self, n_features: int) -> LinearGaussianPolicy:
        return LinearGaussianPolicy(n_features)

    def make_env(self, n_envs: int, max_episode_steps: int | None) -> BatchedPendulum:
        return BatchedPendulum(n_envs, max_episode_steps)

    def behaviour(self, rng: np.random.Generator, n_steps: int) -> tuple[np.ndarray, float]:
        return rng.uniform(-2.0, 2.0, n_steps), 0.25

    def evaluate(self, features, policy, theta, rng) -> dict[str, float]:
        env = BatchedPendulum(self.eval_episodes)
        obs = env.reset([rng] * self.eval_episodes)
        total = np.zeros(self.eval_episodes)
        for _ in range(self.episode_steps):
            obs, reward, _, _ = env.step(policy.sample(theta, features(obs), rng))
            total += reward
        return {"eval_return": float(total.mean())}


# --------------------------------------------------------------------------------------------------
# Figures F5 and F6: the variants, with the step sizes each one's short sweep picked
# --------------------------------------------------------------------------------------------------

#: (alpha, beta) per (algorithm, lambda) on Mountain Car, before division by the 9 active features. The deck
#: gives none (RECON): each is the best, by the mean steps-to-goal of the target policy over 15 behaviour
#: episodes (seeds 0-1, evaluations every 5), of the grid alpha in {0.5, 0.1, 0.01} x beta in {0.1, 0.01, 0.001},
#: extended where the best lay on its edge (beta in {0.5, 2}; for GAC(0.9) alpha = 0.001, beta = 1e-4 and a GTD
#: critic). Larger steps make GAC(0.9) diverge or stall (importance-weighted traces with E_b[(gamma lambda rho)^2] > 1).
MOUNTAIN_CAR_STEP_SIZES: dict[tuple[str, float], tuple[float, float]] = {
    ("offpac", 0.0): (0.5, 0.5),
    ("gac", 0.5): (0.1, 0.1),
    ("gac", 0.9): (0.01, 0.001),
}

#: (alpha, beta) per (algorithm, lambda) on Pendulum (gamma = 0.9), RECON, from single runs of 1000-2000
#: episodes: alpha <= 0.02 lets sigma grow while the critic lags (the actor then sees rho ~ 0 and stops); alpha
#: >= 0.1 lets alpha * rho exceed 2 once sigma is small, the critic diverges and the actor is thrown to |mu| > 2,
#: where uniform behaviour on [-2, 2] gives it no more data (rho ~ 0 for every action): an absorbing collapse.
#: GAC(0.5) needs the smaller beta (its traces enlarge the steps): at beta = 0.001 it collapsed or oscillated.
PENDULUM_STEP_SIZES: dict[tuple[str, float], tuple[float, float]] = {
    ("offpac", 0.0): (0.05, 0.001),
    ("gac", 0.5): (0.05, 0.0003),
}


def _label(algorithm: str, lam: float) -> str:
    return "Off-PAC" if algorithm == "offpac" else f"GAC(λ={lam:g})"


def figure5_configs(episodes: int = 1_000, eval_every: int = 100) -> dict[str, MountainCarOffPolicyConfig]:
    """F5: Off-PAC vs GAC(lambda = 0.5, 0.9) on Mountain Car, keyed by plot label; only the budget varies.

    Plot ``sweep.table("eval")`` with ``x="behaviour_episode", y="eval_steps_to_goal"``.
    """
    return {
        _label(algorithm, lam): MountainCarOffPolicyConfig(
            algorithm=algorithm,
            lam=lam,
            alpha=alpha,
            beta=beta,
            episodes=episodes,
            eval_every=eval_every,
        )
        for (algorithm, lam), (alpha, beta) in MOUNTAIN_CAR_STEP_SIZES.items()
    }


def figure6_configs(episodes: int = 2_000, eval_every: int = 100) -> dict[str, PendulumOffPolicyConfig]:
    """F6: the linear Gaussian actor on Pendulum (Off-PAC and GAC(0.5)), keyed by plot label.

    Plot ``sweep.table("eval")`` with ``x="behaviour_episode", y="eval_return"``.
    """
    return {
        _label(algorithm, lam): PendulumOffPolicyConfig(
            algorithm=algorithm,
            lam=lam,
            alpha=alpha,
            beta=beta,
            episodes=episodes,
            eval_every=eval_every,
        )
        for (algorithm, lam), (alpha, beta) in PENDULUM_STEP_SIZES.items()
    }
