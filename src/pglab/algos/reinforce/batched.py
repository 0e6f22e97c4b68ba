"""A batched multi-run REINFORCE engine: N independent runs on the continuous cart-pole, stepped in lockstep.

Seed 002's Fig. 1 is 150 runs x 50,000 episodes of a 4-64-1 policy; one run at a time spends nearly all its
time in Python overhead. Here every run keeps its own parameters, Adam state, random generators and cart-pole,
and all runs advance together, one *tick* at a time: one vectorised policy forward and one vectorised physics
step (:func:`pglab.envs.cartpole.cartpole_dynamics`) for all runs. A run whose episode ends waits (its lane
idles, consuming no random numbers) until ``min_batch`` runs wait or the first of them has waited ``max_wait``
ticks (default 4); then all waiting runs get their REINFORCE update together and restart (same-step reset).
This costs ~2-5% idle lanes early in training (episodes of ~40 steps), far less later, and divides the
per-update overhead by the number of runs updated together. Runs leave the batch when their budget is spent.

**Same algorithm.** It is :meth:`ReinforceConfig.run <pglab.algos.reinforce.single.ReinforceConfig.run>`, not an
approximation: the same random streams consumed in the same order (see :mod:`pglab.algos.reinforce.single`; action
noise and initial states are drawn ahead in blocks, which leaves each sequence unchanged), the same returns,
baselines and loss, torch's Adam formulas, and float64 parameters, Adam state, returns, weights and physics.
Only the policy's forward/backward passes run in ``compute_dtype`` (float32 by default: half the memory
traffic; relative error ~1e-7, far below the policy's noise sigma = 2.24), with the gradient written out by
hand (tested against torch autograd). Run ``k`` of a batch therefore follows the single run with the same seed
to rounding: the tests check identical episode returns and parameters within 1e-5 (float32; 1e-9 in float64
over 300 episodes). Over many episodes rounding eventually changes one episode's length, after which the two
runs are two samples of the same algorithm. A run's numbers never depend on which other runs share its batch
or when it is updated (every operation is row-wise and each episode is padded to its own window, see below;
tested bitwise), so any split of the seeds into batches, e.g. by ``run_sweep``'s workers, gives the same results.

**Speed** (``benchmarks/reinforce_throughput.py``): no autograd, no per-step allocation of trajectories. Each
tick writes the step's ``[obs, 1, noise]`` into a per-run history ring; an update gathers each ended episode
end-aligned in its own window (the smallest of 64, 128, 256, 512 steps that holds it, so that the rounding of
the sums over steps depends on nothing but the episode) and computes the gradients of all episodes of one
window size with two batched matmuls (:func:`net_grads`). Biases are folded into augmented matrices ``[W; b]``
(inputs carry a constant 1), and a run's parameters and both Adam moments are one ``(3, D)`` block, gathered
and scattered once per update (:func:`adam_step`).

Supported: ``pglab/ContinuousCartPole-v0`` (Box(1) action, +1 reward per step, i.e. ``action_penalty=0``) with
any baseline, one hidden layer of any width (policy and value net) and fixed or learned sigma;
:func:`run_batched` trains anything else one run at a time with ``config.run`` (``ReinforceConfig.run_many`` first
sends Discrete-action configs to :mod:`pglab.algos.reinforce.discrete`).
"""

from __future__ import annotations

import functools
import time
from dataclasses import dataclass, fields
from typing import TYPE_CHECKING

import gymnasium as gym
import numpy as np
from gymnasium.utils import seeding
from tqdm.auto import tqdm

from pglab.algos.common.episodic import discounted_returns, run_generators
from pglab.algos.common.evaluation import summarize_tests
from pglab.envs.cartpole import (
    RESET_HIGH,
    RESET_LOW,
    ContinuousCartPoleEnv,
    cartpole_dynamics,
    cartpole_failed,
)
from pglab.policies import mlp_init_arrays
from pglab.results import RunResult, episodes_frame
from pglab.seeding import eval_seed
from pglab.validation import check_seeds

if TYPE_CHECKING:  # the config imports this engine (for run_group), not the other way round
    from pglab.algos.reinforce.single import ReinforceConfig

#: Fields that may differ between the runs of one batch (everything else must be equal).
PER_RUN_FIELDS = (
    "episodes",
    "learning_rate",
    "baseline",
    "baseline_value",
    "standardize_eps",
    "sigma",
    "value_learning_rate",
)
#: torch.optim.Adam's defaults, which the lab uses.
ADAM_BETAS, ADAM_EPS = (0.9, 0.999), 1e-8
OBS_DIM = 4
#: Columns of a history row: the observation, the constant 1 of the augmented input, the action noise.
_OBS, _ONE, _NOISE = slice(0, OBS_DIM), OBS_DIM, OBS_DIM + 1
#: Initial states are drawn this many episodes ahead per run.
_RESET_BLOCK = 256
#: Action noises are drawn this many steps ahead per run (a power of two; the ring holds two blocks).
_NOISE_BLOCK = 512
#: Update windows: an episode of T steps is padded to the smallest of _MIN_WINDOW * _WINDOW_GROWTH**k >= T.
_MIN_WINDOW, _WINDOW_GROWTH = 64, 2
#: Default bound on how many ticks a run whose episode ended may wait so that ended runs are updated together.
MAX_WAIT = 4


def _zeros(shape, dtype=np.float64) -> np.ndarray:
    """Zeros written now: untouched pages of np.zeros fault expensively later, in the middle of training."""
    out = np.empty(shape, dtype=dtype)
    out.fill(0)
    return out


# --------------------------------------------------------------------------------------------------
# Which configs the engine runs, and the public entry point
# --------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _EnvSpec:
    force_scale: float
    action_bound: float | None
    max_episode_steps: int


@functools.cache
def _env_spec(env_id: str) -> _EnvSpec | None:
    """The cart-pole options of ``env_id`` if the engine can simulate it, else None."""
    env = gym.make(env_id)
    inner, limit = env.unwrapped, env.spec.max_episode_steps
    env.close()
    if not isinstance(inner, ContinuousCartPoleEnv) or inner.action_penalty != 0.0 or limit is None:
        return None
    return _EnvSpec(inner.force_scale, inner.action_bound, int(limit))


def supports(config: ReinforceConfig) -> bool:
    """Whether the engine can train ``config``: the continuous cart-pole (+1 per step), one hidden layer."""
    return (
        len(config.hidden_sizes) == 1
        and (config.baseline != "learned" or len(config.value_hidden_sizes) == 1)
        and _env_spec(config.env_id) is not None
    )


def batch_key(config: ReinforceConfig) -> tuple:
    """Configs with equal keys can share one batch (they differ at most in :data:`PER_RUN_FIELDS`)."""
    return tuple(getattr(config, f.name) for f in fields(config) if f.name not in PER_RUN_FIELDS)


def run_batched(pairs: list[tuple[ReinforceConfig, int]], progress: bool = False) -> list[RunResult]:
    """Train every ``(config, seed)`` pair and return the results in the order of ``pairs``.

    Pairs the engine supports are grouped by :func:`batch_key` and each group is trained as one batch (e.g.
    seed 002's Fig. 1: 5 baseline variants x 30 seeds = 150 runs in one batch); any other pair runs
    ``config.run(seed)``. Each result is what ``config.run(seed)`` gives, in the sense of the module docstring.
    """
    pairs = list(pairs)
    if pairs:
        check_seeds([seed for _, seed in pairs])
    results: list[RunResult | None] = [None] * len(pairs)
    groups: dict[tuple, list[int]] = {}
    for i, (config, seed) in enumerate(pairs):
        if supports(config):
            groups.setdefault(batch_key(config), []).append(i)
        else:
            results[i] = config.run(int(seed))
    for indices in groups.values():
        batch = BatchedReinforce([(pairs[i][0], int(pairs[i][1])) for i in indices])
        batch.train(progress=progress)
        for i, result in zip(indices, batch.results(), strict=True):
            results[i] = result
    return results


# --------------------------------------------------------------------------------------------------
# The networks: x -> ReLU(x W1 + b1) . w2 + b2, one per run, with the forward/backward written out
# --------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Net:
    """Where a one-hidden-layer MLP lives in a run's flat parameter vector: ``[W1; b1]`` ``(5, H)``, ``w2``, ``b2``.

    ``W1`` is the transpose of torch's ``weight``, so that ``[x, 1] @ [W1; b1] = x W1 + b1``.
    """

    start: int
    hidden: int

    @property
    def end(self) -> int:
        return self.start + (OBS_DIM + 2) * self.hidden + 1

    def views(self, params: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``[W1; b1]`` ``(n, 5, H)``, ``w2`` ``(n, H)`` and ``b2`` ``(n,)`` views into ``params`` ``(n, D)``."""
        mid = self.start + (OBS_DIM + 1) * self.hidden
        w1 = params[:, self.start : mid].reshape(-1, OBS_DIM + 1, self.hidden)
        return w1, params[:, mid : mid + self.hidden], params[:, mid + self.hidden]

    def load(self, row: np.ndarray, layers: list[tuple[np.ndarray, np.ndarray]]) -> None:
        """Write torch-layout ``[(weight1, bias1), (weight2, bias2)]`` into one run's parameter ``row``."""
        (weight1, bias1), (weight2, bias2) = layers
        w1, w2, b2 = self.views(row[None])
        w1[0, :OBS_DIM], w1[0, OBS_DIM], w2[0], b2[0] = weight1.T, bias1, weight2[0], bias2[0]

    def unload(self, row: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
        """Inverse of :meth:`load`: torch-layout copies of the layers in ``row``."""
        w1, w2, b2 = self.views(row[None])
        return [(w1[0, :OBS_DIM].T.copy(), w1[0, OBS_DIM].copy()), (w2[0][None].copy(), b2[:1].copy())]


def net_act(w1, w2, b2, x_aug: np.ndarray, hidden: np.ndarray) -> np.ndarray:
    """Run ``k``'s output at its own input ``x_aug[k]`` ``(n, 5)`` for all runs at once: ``(n,)``.

    ``hidden`` is a preallocated ``(n, H)`` buffer of ``w1``'s dtype.
    """
    np.matmul(x_aug[:, None, :], w1, out=hidden[:, None, :])
    np.maximum(hidden, 0.0, out=hidden)
    return np.einsum("nh,nh->n", hidden, w2) + b2


def net_grads(w1, w2, x_aug, pre, grad_out, out) -> None:
    """Write the gradient of ``sum_t grad_out[:, t] * output[:, t]`` wrt ``([W1; b1], w2, b2)`` into ``out``.

    ``x_aug`` ``(n, T, 5)`` are the augmented inputs and ``pre = x_aug [W1; b1]`` ``(n, T, H)`` (both in the compute
    dtype); ``w1``/``w2`` are the float64 parameters; ``out`` are ``(n, 5, H)``, ``(n, H)``, ``(n,)`` views. With
    ``M = 1[pre > 0]`` (ReLU', 0 at 0 as in torch), the sums over steps are ``C = (grad_out x_aug)^T M`` and
    ``d[W1; b1] = C w2``, ``dw2 = sum_i [W1; b1]_i C_i`` (as ``ReLU(pre) = M pre``), ``db2 = sum_t grad_out``:
    two passes over the ``(n, T, H)`` block and no ``(n, T, H)`` intermediate but the mask.
    """
    scaled = x_aug * grad_out[..., None].astype(x_aug.dtype)
    c = np.matmul(scaled.transpose(0, 2, 1), (pre > 0.0).astype(pre.dtype)).astype(np.float64)
    grad_w1, grad_w2, grad_b2 = out
    np.multiply(c, w2[:, None, :], out=grad_w1)
    np.einsum("nih,nih->nh", c, w1, out=grad_w2)
    np.sum(grad_out, axis=1, out=grad_b2)


def standardize(returns: np.ndarray, eps: float) -> np.ndarray:
    """Seed 002's eq. 2: ``(v_t - mean(v)) / (std(v) + eps)`` over one episode (population std, ddof=0).

    The single run's and the Discrete engine's standardized weights (this engine tabulates them per length)."""
    return (returns - returns.mean()) / (returns.std() + eps)


def adam_tables(steps: int) -> tuple[np.ndarray, np.ndarray]:
    """torch Adam's ``1 - beta1**t`` and ``sqrt(1 - beta2**t)`` for ``t = 0..steps`` (Python floats, as torch)."""
    beta1, beta2 = ADAM_BETAS
    correction1 = np.array([1.0 - beta1 ** float(t) for t in range(steps + 1)])
    correction2_sqrt = np.array([(1.0 - beta2 ** float(t)) ** 0.5 for t in range(steps + 1)])
    return correction1, correction2_sqrt


def adam_step(
    block: np.ndarray, grads: np.ndarray, neg_lr: np.ndarray, correction1, correction2_sqrt
) -> None:
    """torch.optim.Adam's update, in place, for a ``(n, 3, D)`` block of [params, exp_avg, exp_avg_sq] rows.

    ``neg_lr`` is ``-lr`` ``(n, D)``; ``correction1``/``correction2_sqrt`` ``(n,)`` are the bias corrections at
    each row's new step count.
    """
    beta1, beta2 = ADAM_BETAS
    params, exp_avg, exp_avg_sq = block[:, 0], block[:, 1], block[:, 2]
    exp_avg += (1.0 - beta1) * (grads - exp_avg)  # exp_avg.lerp_(grad, 1 - beta1)
    exp_avg_sq *= beta2
    exp_avg_sq += (1.0 - beta2) * grads * grads  # .addcmul_(grad, grad, value=1 - beta2)
    denom = np.sqrt(exp_avg_sq)
    denom /= correction2_sqrt[:, None]
    denom += ADAM_EPS
    step = neg_lr / correction1[:, None]  # param.addcdiv_(exp_avg, denom, value=-lr / correction1)
    step *= exp_avg
    step /= denom
    params += step


# --------------------------------------------------------------------------------------------------
# The engine
# --------------------------------------------------------------------------------------------------


class BatchedReinforce:
    """N independent REINFORCE runs (``(config, seed)`` pairs of one :func:`batch_key`) trained in lockstep.

    ``train()``, then ``results()``. ``compute_dtype`` is the dtype of the policy's forward and backward passes;
    ``max_wait`` and ``min_batch`` (default N / 8) control how ended runs are gathered for an update (see the
    module docstring; ``max_wait=0`` updates every run as soon as its episode ends). None of the three is part of
    the algorithm: results agree with ``ReinforceConfig.run`` for any of them. ``run_steps`` counts the
    environment steps of all runs so far.
    """

    #: Per-run arrays (first axis: the runs still training), compacted when runs finish.
    _PER_RUN = (
        "run_id", "budget", "shift", "divisor", "learned", "neg_lr", "block", "adam_steps", "sigma", "acting",
        "history", "noise", "noise_drawn", "noise_used", "reset_draws", "state", "current", "episode_steps",
        "episode", "active", "end_tick",
    )  # fmt: skip

    def __init__(
        self,
        pairs: list[tuple[ReinforceConfig, int]],
        compute_dtype=np.float32,
        max_wait: int = MAX_WAIT,
        min_batch: int | None = None,
    ) -> None:
        if not pairs:
            raise ValueError("BatchedReinforce needs at least one (config, seed) pair")
        self.configs = [c for c, _ in pairs]
        self.seeds = [int(s) for _, s in pairs]
        self._check_batch()
        first = self.configs[0]
        self.env = _env_spec(first.env_id)
        self.max_steps = self.env.max_episode_steps
        self._set_options(compute_dtype, max_wait, min_batch)
        self.learn_sigma = first.learn_sigma
        size = self._layout()
        widest = self._return_tables()
        self._per_run_settings(size)
        self._init_parameters(size)
        self._init_envs(widest)
        # Logs (indexed by run id) and the finished runs' final parameters.
        n = len(self.configs)
        self.log_length = _zeros((n, int(self.budget.max())), np.int64)
        self.log_wall = _zeros((n, int(self.budget.max())))
        self.final_params = _zeros((n, size))
        self.train_wall = np.zeros(n)
        self._bind()

    def _check_batch(self) -> None:
        """Every config is one the engine supports, and they differ at most in :data:`PER_RUN_FIELDS`."""
        first = self.configs[0]
        for config in self.configs:
            if not supports(config):
                raise ValueError(
                    f"BatchedReinforce cannot run {config!r}; see pglab.algos.reinforce.batched.supports"
                )
            if batch_key(config) != batch_key(first):
                differ = [
                    f.name
                    for f in fields(config)
                    if f.name not in PER_RUN_FIELDS and getattr(config, f.name) != getattr(first, f.name)
                ]
                raise ValueError(
                    f"BatchedReinforce: runs of one batch may differ only in {PER_RUN_FIELDS}, not {differ}"
                )

    def _set_options(self, compute_dtype, max_wait: int, min_batch: int | None) -> None:
        """Validate and store the engine's options (none of them is part of the algorithm)."""
        self.dtype = np.dtype(compute_dtype)
        if self.dtype not in (np.float32, np.float64):
            raise ValueError(
                f"BatchedReinforce.compute_dtype must be float32 or float64, got {compute_dtype!r}"
            )
        if isinstance(max_wait, bool) or not isinstance(max_wait, int) or max_wait < 0:
            raise ValueError(f"BatchedReinforce.max_wait must be an int >= 0, got {max_wait!r}")
        min_batch = max(1, len(self.configs) // 8) if min_batch is None else min_batch
        if isinstance(min_batch, bool) or not isinstance(min_batch, int) or min_batch < 1:
            raise ValueError(f"BatchedReinforce.min_batch must be an int >= 1 or None, got {min_batch!r}")
        self.max_wait, self.min_batch = max_wait, min_batch

    def _layout(self) -> int:
        """Parameter layout: policy net, log-std (if learned), value net (if any run has a learned baseline).
        Returns the parameter count D of a run."""
        first = self.configs[0]
        self.policy_net = Net(0, first.hidden_sizes[0])
        self.log_std_index = self.policy_net.end
        self.value_start = self.log_std_index + int(self.learn_sigma)
        any_learned = any(c.baseline == "learned" for c in self.configs)
        self.value_net = Net(self.value_start, first.value_hidden_sizes[0]) if any_learned else None
        return self.value_net.end if any_learned else self.value_start

    def _return_tables(self) -> int:
        """Update windows and the returns-to-go tables; returns the widest window."""
        steps = self.max_steps
        # Update windows: each episode is padded to its own window (the smallest of 64, 128, ... holding it), so
        # that the rounding of its gradient's sums never depends on which other episodes share the update.
        windows = [_MIN_WINDOW]
        while windows[-1] < steps:
            windows.append(windows[-1] * _WINDOW_GROWTH)
        self.window_of = np.array(windows)[np.searchsorted(windows, np.arange(steps + 1))]
        widest = int(self.window_of[steps])
        # Returns-to-go of a +1-per-step episode with s steps left, and each length's mean and std of them,
        # computed exactly as the single run does (same arrays, same numpy calls), so the weights agree bitwise.
        self.returns_left = np.concatenate(
            [[0.0], discounted_returns(np.ones(widest), self.configs[0].gamma)[::-1]]
        )
        self.returns_mean, self.returns_std = np.zeros(steps + 1), np.zeros(steps + 1)
        for length in range(1, steps + 1):
            episode_returns = np.ascontiguousarray(self.returns_left[length:0:-1])
            self.returns_mean[length], self.returns_std[length] = (
                episode_returns.mean(),
                episode_returns.std(),
            )
        self.positions = np.arange(widest)
        return widest

    def _per_run_settings(self, size: int) -> None:
        """Budgets, baseline weights and step sizes of each run."""
        # Per-run settings. The policy weight of an episode of length T is w_t = (v_t - shift[T]) / divisor[T]:
        # none (0, 1), constant (B, 1), standardized (mean, std + eps of the episode's v); learned: v_t - V(s_t).
        n, steps = len(self.configs), self.max_steps
        self.run_id = np.arange(n)
        self.budget = np.array([c.episodes for c in self.configs])
        self.shift, self.divisor = np.zeros((n, steps + 1)), np.ones((n, steps + 1))
        for k, config in enumerate(self.configs):
            if config.baseline == "constant":
                self.shift[k] = config.baseline_value
            elif config.baseline == "standardized":
                self.shift[k], self.divisor[k] = self.returns_mean, self.returns_std + config.standardize_eps
        self.learned = np.array([c.baseline == "learned" for c in self.configs])
        self.neg_lr = np.empty((n, size))
        self.neg_lr[:, : self.value_start] = -np.array([c.learning_rate for c in self.configs])[:, None]
        self.neg_lr[:, self.value_start :] = -np.array([c.value_learning_rate for c in self.configs])[:, None]

    def _init_parameters(self, size: int) -> None:
        """Each run's initial parameters (stream 1 of its seed), Adam state and generators."""
        # Parameters (stream 1) and Adam moments, one (3, D) block per run; env and noise generators.
        first = self.configs[0]
        self.block = _zeros((len(self.configs), 3, size))
        self.action_rngs, self.env_rngs = [], []
        for k, (config, seed) in enumerate(zip(self.configs, self.seeds, strict=True)):
            init_rng, action_rng = run_generators(seed)
            self.action_rngs.append(action_rng)
            self.env_rngs.append(seeding.np_random(seed)[0])
            params = self.block[k, 0]
            self.policy_net.load(
                params, mlp_init_arrays((OBS_DIM, *first.hidden_sizes, 1), config.init, init_rng)
            )
            if config.learn_sigma:
                params[self.log_std_index] = np.log(config.sigma)
            if config.baseline == "learned":
                sizes = (OBS_DIM, *first.value_hidden_sizes, 1)
                self.value_net.load(params, mlp_init_arrays(sizes, config.value_init, init_rng))
        self.adam_steps = np.zeros(len(self.configs), dtype=np.int64)
        self.correction1, self.correction2_sqrt = adam_tables(int(self.budget.max()))
        self.sigma = np.array([c.sigma for c in self.configs])
        if self.learn_sigma:
            self.sigma = np.exp(self.block[:, 0, self.log_std_index])
        # The policy's parameters in compute_dtype, for acting; refreshed after each update.
        self.acting = self.block[:, 0, : self.policy_net.end].astype(self.dtype)

    def _init_envs(self, widest: int) -> None:
        """Each run's cart-pole (initial states from its env generator), history ring and episode counters."""
        # Environments; `current` is each run's history row of this tick: [obs, 1, noise]. The history keeps
        # the last `ring` ticks, enough for an episode that ended up to max_wait ticks ago.
        n = len(self.configs)
        self.ring = widest + self.max_wait
        self.history = _zeros((n, self.ring, OBS_DIM + 2), self.dtype)
        self.noise = _zeros((n, 2 * _NOISE_BLOCK))
        self.noise_drawn = np.zeros(n, dtype=np.int64)
        self.noise_used = np.zeros(n, dtype=np.int64)
        self.reset_draws = _zeros((n, _RESET_BLOCK, OBS_DIM))
        for k in range(n):
            self._draw_initial_states(k)
        self.state = self.reset_draws[:, 0].copy()
        self.current = _zeros((n, OBS_DIM + 2), self.dtype)
        self.current[:, _OBS] = self.state.astype(np.float32)
        self.current[:, _ONE] = 1.0
        self.episode_steps = np.zeros(n, dtype=np.int64)
        self.episode = np.zeros(n, dtype=np.int64)
        self.active = np.ones(n, dtype=bool)  # False: the episode ended, the run waits for its update
        self.end_tick = np.zeros(n, dtype=np.int64)
        self.waiting, self.waiting_since = 0, 0
        self.tick = 0
        self.run_steps = 0

    def _bind(self) -> None:
        """(Re)build the acting views and buffers for the runs currently in the batch."""
        self.policy = self.policy_net.views(self.acting)
        self.hidden = _zeros((len(self.run_id), self.policy_net.hidden), self.dtype)
        self.action = _zeros(len(self.run_id))
        self.lanes = np.arange(len(self.run_id))

    def _draw_initial_states(self, k: int) -> None:
        """The next block of initial states U(-0.05, 0.05)^4 of run ``k`` from its env generator (as gymnasium).

        ``Generator.uniform(low, high, size)`` is ``low + (high - low) * random(size)``: the same numbers.
        """
        draws = self.env_rngs[k].random((_RESET_BLOCK, OBS_DIM))
        self.reset_draws[k] = RESET_LOW + (RESET_HIGH - RESET_LOW) * draws

    # --- training ---------------------------------------------------------------------------------

    def _draw_noise(self) -> None:
        """Keep at least half a block of undrawn-but-unused action noise (stream 2) per run, in a two-block ring.

        Called every half block of ticks; a run uses at most one noise per tick, so it never runs out, and a
        new block only overwrites noises that were used.
        """
        for k in np.flatnonzero(self.noise_drawn - self.noise_used < _NOISE_BLOCK):
            start = self.noise_drawn[k] % (2 * _NOISE_BLOCK)
            self.noise[k, start : start + _NOISE_BLOCK] = self.action_rngs[k].standard_normal(_NOISE_BLOCK)
            self.noise_drawn[k] += _NOISE_BLOCK

    def train(self, progress: bool = False, max_seconds: float | None = None) -> None:
        """Train until every run has spent its episode budget (or ``max_seconds`` passed: for benchmarks).

        Each tick steps every run; a run whose episode ends waits (its lane idles: no noise is consumed) until
        ``min_batch`` runs (default N / 8) wait or the first of them has waited ``max_wait`` ticks; then all
        waiting runs are updated together and restart.
        """
        bar = tqdm(total=int(self.budget.sum()), disable=not progress, desc=f"REINFORCE x{len(self.seeds)}")
        start = time.perf_counter()
        bound, force_scale, steps = self.env.action_bound, self.env.force_scale, self.max_steps
        round_obs = self.dtype != np.float32  # float32 history rows round the observation by themselves
        noise_mask = 2 * _NOISE_BLOCK - 1
        active_count = len(self.run_id)
        while len(self.run_id):
            if self.tick % (_NOISE_BLOCK // 2) == 0:
                self._draw_noise()
            current, action = self.current, self.action
            noise = self.noise[self.lanes, self.noise_used & noise_mask]
            current[:, _NOISE] = noise
            self.history[:, self.tick % self.ring] = current
            np.multiply(self.sigma, noise, out=action)
            action += net_act(*self.policy, current[:, :_NOISE], self.hidden)  # a = mu + sigma * eps
            if bound is not None:  # the env's np.clip, for finite actions
                np.maximum(action, -bound, out=action)
                np.minimum(action, bound, out=action)
            cartpole_dynamics(
                self.state, action if force_scale == 1.0 else force_scale * action, out=self.state
            )
            current[:, _OBS] = self.state.astype(np.float32) if round_obs else self.state
            self.noise_used += self.active
            self.episode_steps += self.active
            done = cartpole_failed(self.state)
            done |= self.episode_steps >= steps
            done &= self.active
            self.run_steps += active_count
            if done.any():
                ended = np.flatnonzero(done)
                self.active[ended] = False
                self.end_tick[ended] = self.tick
                if not self.waiting:
                    self.waiting_since = self.tick
                self.waiting += len(ended)
                active_count -= len(ended)
            if self.waiting and (
                self.waiting >= self.min_batch or self.tick - self.waiting_since >= self.max_wait
            ):
                runs = np.flatnonzero(~self.active)
                lengths = self.episode_steps[runs]
                self._update(runs, lengths)
                self._end_episodes(runs, lengths, time.perf_counter() - start)
                active_count = len(self.run_id)
                if progress:
                    bar.update(len(runs))
                if max_seconds is not None and time.perf_counter() - start > max_seconds:
                    break
            self.tick += 1
        bar.close()

    def _update(self, runs: np.ndarray, lengths: np.ndarray) -> None:
        """One REINFORCE step (and value step) for each run in ``runs``, whose episode of ``lengths`` has ended.

        Every episode is gathered end-aligned in the widest window of this update; the elementwise work (weights,
        coefficients) is done once, and the sums over steps per window size, on each episode's own window (its
        last ``window_of[T]`` columns), so that they do not depend on the other episodes of the update.
        """
        block = self.block[runs]
        windows = self.window_of[lengths]
        widest = int(windows.max())
        first = self.end_tick[runs] - (widest - 1)  # the episodes end at their own last tick
        history = self.history[runs[:, None], (first[:, None] + self.positions[:widest]) % self.ring]
        valid = self.positions[:widest] >= (widest - lengths)[:, None]
        returns = self.returns_left[widest:0:-1]  # v_t at window position j has widest - j steps left
        weights = returns - self.shift[runs, lengths][:, None]
        weights /= self.divisor[runs, lengths][:, None]
        groups = [(widest - window, np.flatnonzero(windows == window)) for window in set(windows.tolist())]
        grads = np.zeros((len(runs), block.shape[2]))
        if self.value_net is not None:
            self._value_step(runs, lengths, history, valid, returns, block, weights, grads, groups)

        # loss = -(1/T) sum_t w_t log N(a_t; mu_t, sigma^2) with a_t = mu_t + sigma eps_t, hence
        # d loss / d mu_t = -(w_t / T) eps_t / sigma and d loss / d log sigma = -(1/T) sum_t w_t (eps_t^2 - 1).
        coef = np.where(valid, weights, 0.0)
        coef /= lengths[:, None]
        grad_mean = coef * history[..., _NOISE]
        grad_mean /= -self.sigma[runs][:, None]
        w1, w2, _ = self.policy_net.views(block[:, 0])
        for cut, group in groups:
            x_aug = history[group, cut:, :_NOISE]
            pre = np.matmul(x_aug, self.policy_net.views(self.acting[runs[group]])[0])
            rows = grads[group]
            net_grads(w1[group], w2[group], x_aug, pre, grad_mean[group, cut:], self.policy_net.views(rows))
            if self.learn_sigma:
                noise = history[group, cut:, _NOISE]
                rows[:, self.log_std_index] = -(coef[group, cut:] * (noise * noise - 1.0)).sum(axis=1)
            grads[group] = rows

        steps = self.adam_steps[runs] + 1
        self.adam_steps[runs] = steps
        with np.errstate(over="ignore", invalid="ignore"):  # a diverging run is reported just below
            adam_step(block, grads, self.neg_lr[runs], self.correction1[steps], self.correction2_sqrt[steps])
        if not np.isfinite(block[:, 0]).all():
            bad = runs[np.flatnonzero(~np.isfinite(block[:, 0]).all(axis=1))[0]]
            seed, episode = self.seeds[self.run_id[bad]], self.episode[bad]
            raise FloatingPointError(f"REINFORCE seed {seed}: non-finite parameters after episode {episode}")
        self.block[runs] = block
        self.acting[runs] = block[:, 0, : self.policy_net.end]
        if self.learn_sigma:
            self.sigma[runs] = np.exp(block[:, 0, self.log_std_index])

    def _value_step(self, runs, lengths, history, valid, returns, block, weights, grads, groups) -> None:
        """Learned baseline: w_t = v_t - V(s_t) into ``weights`` and the gradient of mse_loss(V, v) into ``grads``."""
        for cut, group in groups:
            members = group[self.learned[runs[group]]]
            if not len(members):
                continue
            w1, w2, b2 = self.value_net.views(block[members, 0])
            x_aug = history[members, cut:, :_NOISE]
            pre = np.matmul(x_aug, w1.astype(self.dtype))
            values = np.einsum("nth,nh->nt", np.maximum(pre, 0.0), w2.astype(self.dtype)) + b2[:, None]
            weights[members, cut:] = returns[cut:] - values
            # d/dV_t of torch's mse_loss(V, v) = mean_t (V_t - v_t)^2 over the episode's steps.
            grad_values = np.where(valid[members, cut:], 2.0 * (values - returns[cut:]), 0.0)
            grad_values /= lengths[members, None]
            rows = grads[members]
            net_grads(w1, w2, x_aug, pre, grad_values, self.value_net.views(rows))
            grads[members] = rows

    def _end_episodes(self, runs: np.ndarray, lengths: np.ndarray, wall: float) -> None:
        """Log the ended episodes, restart their runs (same-step reset) and retire runs whose budget is spent."""
        ids, episode = self.run_id[runs], self.episode[runs]
        self.log_length[ids, episode] = lengths
        self.log_wall[ids, episode] = wall
        episode += 1
        self.episode[runs] = episode
        slot = episode % _RESET_BLOCK  # episode e starts from draw e of the run's env generator
        for k in runs[slot == 0]:
            self._draw_initial_states(k)
        state = self.reset_draws[runs, slot]
        self.state[runs] = state
        self.current[runs, _OBS] = state.astype(np.float32)
        self.episode_steps[runs] = 0
        self.active[runs] = True
        self.waiting = 0
        finished = episode == self.budget[runs]
        if finished.any():
            self._retire(runs[finished])

    def _retire(self, finished: np.ndarray) -> None:
        """Remove the runs that have spent their budget from the batch; the others keep stepping."""
        ids = self.run_id[finished]
        self.final_params[ids] = self.block[finished, 0]
        self.train_wall[ids] = self.log_wall[ids, self.episode[finished] - 1]
        keep = np.ones(len(self.run_id), dtype=bool)
        keep[finished] = False
        for name in self._PER_RUN:
            setattr(self, name, getattr(self, name)[keep])
        self.action_rngs = [rng for rng, kept in zip(self.action_rngs, keep, strict=True) if kept]
        self.env_rngs = [rng for rng, kept in zip(self.env_rngs, keep, strict=True) if kept]
        self._bind()

    # --- results ----------------------------------------------------------------------------------

    def policy_arrays(self, k: int) -> list[tuple[np.ndarray, np.ndarray]]:
        """Run ``k``'s final policy layers as torch-layout ``(weight, bias)`` arrays (after training)."""
        return self.policy_net.unload(self.final_params[k])

    def value_arrays(self, k: int) -> list[tuple[np.ndarray, np.ndarray]]:
        """Run ``k``'s final value layers (learned baseline) as torch-layout ``(weight, bias)`` arrays."""
        return self.value_net.unload(self.final_params[k])

    def results(self) -> list[RunResult]:
        """One RunResult per run, in the order of the pairs, with its deterministic test episodes."""
        if len(self.run_id):
            raise RuntimeError("BatchedReinforce.results(): training has not finished")
        start = time.perf_counter()
        test_returns = self._test()
        test_wall = (time.perf_counter() - start) / len(self.seeds)
        batch_wall = float(self.train_wall.max())
        out = []
        for k, config in enumerate(self.configs):
            lengths = self.log_length[k, : config.episodes]
            scalars, table = summarize_tests(test_returns[k].tolist(), test_returns[k].astype(int).tolist())
            sigma = np.exp(self.final_params[k, self.log_std_index]) if config.learn_sigma else config.sigma
            scalars.update(
                train_wall_s=float(self.train_wall[k]),
                test_wall_s=test_wall,
                final_sigma=float(sigma),
                batch_runs=float(len(self.seeds)),
                batch_train_wall_s=batch_wall,
                amortized_train_wall_s=batch_wall / len(self.seeds),
            )
            walls = self.log_wall[k, : config.episodes].tolist()
            frame = episodes_frame(lengths.astype(np.float64).tolist(), lengths.tolist(), walls)
            out.append(RunResult(frame, {"test": table}, scalars))
        return out

    def _test(self) -> list[np.ndarray]:
        """Every run's deterministic test returns (episode ``i`` reset with ``eval_seed(seed, i)``), in lockstep."""
        counts = [c.test_episodes for c in self.configs]
        owner = np.repeat(np.arange(len(self.seeds)), counts)
        starts = [
            seeding.np_random(eval_seed(seed, i))[0].uniform(RESET_LOW, RESET_HIGH, size=OBS_DIM)
            for seed, count in zip(self.seeds, counts, strict=True)
            for i in range(count)
        ]
        state = np.array(starts).reshape(-1, OBS_DIM)
        policy = self.policy_net.views(self.final_params[owner, : self.policy_net.end].astype(self.dtype))
        hidden = _zeros((len(owner), self.policy_net.hidden), self.dtype)
        x_aug = np.ones((len(owner), OBS_DIM + 1), dtype=self.dtype)
        length = np.zeros(len(owner), dtype=np.int64)
        alive = np.ones(len(owner), dtype=bool)
        bound = self.env.action_bound
        for _ in range(self.max_steps):
            if not alive.any():
                break
            x_aug[:, _OBS] = state.astype(np.float32)
            action = net_act(*policy, x_aug, hidden).astype(np.float64)
            if bound is not None:
                np.clip(action, -bound, bound, out=action)
            cartpole_dynamics(state, self.env.force_scale * action, out=state)
            length += alive
            alive &= ~cartpole_failed(state)
        return np.split(length.astype(np.float64), np.cumsum(counts)[:-1])
