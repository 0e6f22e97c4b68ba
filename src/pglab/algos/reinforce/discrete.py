"""A batched REINFORCE engine for Discrete-action envs (CartPole-v1, Acrobot-v1, LunarLander-v3): N runs in lockstep.

Seed 004's REINFORCE on LunarLander-v3 is 5 runs x 30,000 episodes; one run at a time
(:meth:`ReinforceConfig.run <pglab.algos.reinforce.single.ReinforceConfig.run>`) spends most of each step in a
torch forward and ``Generator.choice``. Here every run keeps its own parameters, Adam state, generators and env,
and all runs advance together, one *tick* at a time: one numpy float64 policy forward for all runs
(``BatchedMLP``), one categorical draw per run, one step of every env (the numpy twins of CartPole-v1 and
Acrobot-v1, else ``GymLanes``: one gymnasium env per run; both from :mod:`pglab.algos.actor_critic`). A run whose
episode ends gets its REINFORCE update (policy, and value net for the learned baseline) at once, from its own
episode alone, and restarts in the same tick, so no lane ever idles. Runs leave the batch when their budget is
spent.

**Same algorithm.** Run ``k`` of a batch is ``ReinforceConfig.run(seed_k)``: the same random streams consumed in
the same order (module docstring of :mod:`pglab.algos.reinforce.single`: initial layers from ``init``, one uniform
per step from ``actions``, turned into an action as ``Generator.choice(n, p)`` does; the uniforms are drawn in
blocks, which leaves the sequence unchanged; the env reset with the seed's generator and continued), the same
returns-to-go (:func:`~pglab.algos.common.episodic.discounted_returns`), baselines and losses, gradients written out
by hand (checked against the single run's torch autograd by the tests), and torch's Adam formulas
(:func:`~pglab.algos.reinforce.batched.adam_step`), all in float64. Only rounding differs (numpy's matmul and exp
against torch's kernels): the tests find identical episodes and parameters within 1e-10 of the single run's. Over
a long run rounding may eventually flip one sampled action, after which the two runs are two samples of the same
algorithm. Each update reads only its own run's rows, so a run's numbers do not depend on the other runs of its
batch (tested bitwise).

Supported: any env with a Discrete action space and a time limit, every baseline (none, constant, standardized,
learned) and init scheme, any hidden widths (``sigma`` and ``learn_sigma`` do not apply to a categorical policy,
as in the single run). Runs of one batch share the env and the network widths
(:func:`batch_key`); everything else may differ per run. :func:`run_batched` is the REINFORCE entry point: it
sends these configs here and every other one to :func:`pglab.algos.reinforce.batched.run_batched` (the
continuous cart-pole engine, or one run at a time).
"""

from __future__ import annotations

import functools
import time
from typing import TYPE_CHECKING

import gymnasium as gym
import numpy as np
import torch
from gymnasium.utils import seeding
from tqdm.auto import tqdm

from pglab.algos.actor_critic import BATCHED_ENVS, BatchedMLP, GymLanes
from pglab.algos.common.episodic import discounted_returns, run_generators
from pglab.algos.common.evaluation import run_tests
from pglab.algos.reinforce.batched import adam_step, adam_tables, standardize
from pglab.algos.reinforce.batched import run_batched as run_continuous_or_single
from pglab.policies import CategoricalMLPPolicy, mlp_init_arrays
from pglab.results import RunResult, episodes_frame
from pglab.validation import check_seeds

if TYPE_CHECKING:  # the config imports this engine (for run_group), not the other way round
    from pglab.algos.reinforce.single import ReinforceConfig

#: Fields that every run of one batch shares: the env and the shapes of the networks acted with in lockstep.
SHARED_FIELDS = ("env_id", "hidden_sizes", "value_hidden_sizes")
#: Action uniforms are drawn this many steps ahead per run.
_UNIFORM_BLOCK = 1024


# --------------------------------------------------------------------------------------------------
# Which configs the engine runs, and the REINFORCE entry point
# --------------------------------------------------------------------------------------------------


@functools.cache
def _env_shape(env_id: str) -> tuple[int, int, int | None] | None:
    """``(obs_dim, n_actions, max_episode_steps)`` of ``env_id`` if its actions are Discrete, else None."""
    env = gym.make(env_id)
    space, obs_space, limit = env.action_space, env.observation_space, env.spec.max_episode_steps
    env.close()
    if not isinstance(space, gym.spaces.Discrete):
        return None
    return int(np.prod(obs_space.shape)), int(space.n), limit


def supports(config: ReinforceConfig) -> bool:
    """Whether the engine can train ``config``: a Discrete-action env with a time limit (episode buffers)."""
    shape = _env_shape(config.env_id)
    return shape is not None and shape[2] is not None


def batch_key(config: ReinforceConfig) -> tuple:
    """Configs with equal keys can share one batch (they agree in :data:`SHARED_FIELDS`)."""
    return tuple(getattr(config, name) for name in SHARED_FIELDS)


def run_batched(pairs: list[tuple[ReinforceConfig, int]], progress: bool = False) -> list[RunResult]:
    """Train every ``(config, seed)`` pair and return the results in the order of ``pairs``.

    Discrete-action pairs are grouped by :func:`batch_key` and each group trains as one
    :class:`BatchedDiscreteReinforce`; the others go to :func:`pglab.algos.reinforce.batched.run_batched`
    (the continuous cart-pole engine where it applies, else ``config.run``). Each result is what
    ``config.run(seed)`` gives, in the sense of the module docstrings.
    """
    pairs = list(pairs)
    if pairs:
        check_seeds([seed for _, seed in pairs])
    results: list[RunResult | None] = [None] * len(pairs)
    groups: dict[tuple, list[int]] = {}
    others = []
    for i, (config, _) in enumerate(pairs):
        if supports(config):
            groups.setdefault(batch_key(config), []).append(i)
        else:
            others.append(i)
    for indices in groups.values():
        batch = BatchedDiscreteReinforce([(pairs[i][0], int(pairs[i][1])) for i in indices])
        batch.train(progress=progress)
        for i, result in zip(indices, batch.results(), strict=True):
            results[i] = result
    if others:
        rest = run_continuous_or_single([pairs[i] for i in others], progress=progress)
        for i, result in zip(others, rest, strict=True):
            results[i] = result
    return results


# --------------------------------------------------------------------------------------------------
# Acting and the gradient of one episode
# --------------------------------------------------------------------------------------------------


def log_softmax(logits: np.ndarray) -> np.ndarray:
    """``logits - logsumexp(logits)`` over the last axis (torch's ``Categorical(logits=...)`` normalisation)."""
    peak = logits.max(axis=-1, keepdims=True)
    return logits - (np.log(np.exp(logits - peak).sum(axis=-1, keepdims=True)) + peak)


def categorical_sample(logits: np.ndarray, uniforms: np.ndarray) -> np.ndarray:
    """One action per row of ``logits`` ``(n, A)`` from one uniform per row, as ``Generator.choice(A, p=probs)``.

    ``probs`` is the softmax of the normalised logits (as the single run's ``Categorical.probs``); ``choice``
    returns the first index whose normalised cumulative probability exceeds the uniform.
    """
    normalized = log_softmax(logits)
    probs = np.exp(normalized - normalized.max(axis=-1, keepdims=True))
    probs /= probs.sum(axis=-1, keepdims=True)
    cdf = np.cumsum(probs, axis=-1)
    cdf /= cdf[:, -1:]
    return (cdf <= uniforms[:, None]).sum(axis=-1)  # cdf.searchsorted(u, side="right")


def sequence_backward(layers, inputs: list[np.ndarray], grad_out: np.ndarray, grads) -> None:
    """Write the gradient of ``sum_t grad_out[:, t] . output[:, t]`` wrt every layer into the views ``grads``.

    ``layers`` and ``inputs`` are :meth:`BatchedMLP.forward`'s (inputs ``(n, T, in)``), ``grad_out`` is
    ``(n, T, out)``: per layer ``dW = input^T delta`` and ``db = sum_t delta`` (the sums over the episode's steps),
    and the ReLU's derivative is 1 where its output is > 0 (torch's convention).
    """
    delta = grad_out
    for k in range(len(layers) - 1, -1, -1):
        grad_w, grad_b = grads[k]
        np.matmul(inputs[k].transpose(0, 2, 1), delta, out=grad_w)
        np.sum(delta, axis=1, out=grad_b)
        if k:
            delta = np.matmul(delta, layers[k][0].transpose(0, 2, 1))
            delta *= inputs[k] > 0.0


# --------------------------------------------------------------------------------------------------
# The engine
# --------------------------------------------------------------------------------------------------


class BatchedDiscreteReinforce:
    """N REINFORCE runs (``(config, seed)`` pairs of one :func:`batch_key`) on a Discrete-action env, in lockstep.

    ``train()``, then ``results()``. ``run_steps`` counts the environment steps of all runs so far.
    """

    #: Per-run arrays (first axis: the runs still training), compacted when runs finish.
    _PER_RUN = ("run_id", "budget", "block", "acting", "neg_lr", "adam_steps", "uniforms", "obs", "total",
                "length", "episode", "obs_buffer", "action_buffer", "reward_buffer")  # fmt: skip

    def __init__(self, pairs: list[tuple[ReinforceConfig, int]]) -> None:
        if not pairs:
            raise ValueError("BatchedDiscreteReinforce needs at least one (config, seed) pair, got none")
        self.configs = [config for config, _ in pairs]
        self.seeds = check_seeds([seed for _, seed in pairs])
        self._check_batch()
        first = self.configs[0]
        self.obs_dim, self.n_actions, self.max_steps = _env_shape(first.env_id)
        n = len(self.seeds)
        twin = BATCHED_ENVS.get(first.env_id)
        self.env = twin(n, max_episode_steps=self.max_steps) if twin else GymLanes(first.env_id, n)
        self.policy_net = BatchedMLP((self.obs_dim, *first.hidden_sizes, self.n_actions))
        self.value_net = BatchedMLP((self.obs_dim, *first.value_hidden_sizes, 1))
        self.learned = np.array([config.baseline == "learned" for config in self.configs])
        self.size = self.policy_net.end + (self.value_net.end if self.learned.any() else 0)

        # Parameters (stream 1) and both Adam moments: one (3, D) block per run, [policy | value net].
        self.run_id = np.arange(n)
        self.budget = np.array([config.episodes for config in self.configs])
        self.block = np.zeros((n, 3, self.size))
        self.neg_lr = np.zeros((n, self.size))
        self.action_rngs, self.env_rngs = [], []
        for k, (config, seed) in enumerate(zip(self.configs, self.seeds, strict=True)):
            init_rng, action_rng = run_generators(seed)
            self.policy_net.load(
                self.block[k, 0, : self.policy_net.end],
                mlp_init_arrays(self.policy_net.sizes, config.init, init_rng),
            )
            self.neg_lr[k, : self.policy_net.end] = -config.learning_rate
            if config.baseline == "learned":
                self.value_net.load(
                    self.block[k, 0, self.policy_net.end :],
                    mlp_init_arrays(self.value_net.sizes, config.value_init, init_rng),
                )
                self.neg_lr[k, self.policy_net.end :] = -config.value_learning_rate
            self.action_rngs.append(action_rng)
            self.env_rngs.append(seeding.np_random(seed)[0])  # as env.reset(seed=seed), then env.reset()
        self.acting = self.block[:, 0, : self.policy_net.end].copy()  # contiguous, refreshed after updates
        self.adam_steps = np.zeros(n, dtype=np.int64)
        self.correction1, self.correction2_sqrt = adam_tables(int(self.budget.max()))

        # Envs and each run's current episode (observations as float64, as the single run's torch tensors).
        self.uniforms = np.zeros((n, _UNIFORM_BLOCK))
        self.obs = self.env.reset(self.env_rngs).astype(np.float64)
        self.total, self.length = np.zeros(n), np.zeros(n, dtype=np.int64)
        self.episode = np.zeros(n, dtype=np.int64)
        self.obs_buffer = np.zeros((n, self.max_steps, self.obs_dim))
        self.action_buffer = np.zeros((n, self.max_steps), dtype=np.int64)
        self.reward_buffer = np.zeros((n, self.max_steps))
        self.tick, self.run_steps = 0, 0
        # Logs (indexed by run id) and the finished runs' final parameters.
        self.log_return = np.zeros((n, int(self.budget.max())))
        self.log_length = np.zeros((n, int(self.budget.max())), dtype=np.int64)
        self.log_wall = np.zeros((n, int(self.budget.max())))
        self.final_params = np.zeros((n, self.size))
        self.train_wall = np.zeros(n)
        self._bind()

    def _check_batch(self) -> None:
        """Every config has a Discrete-action env with a time limit, and all agree in :data:`SHARED_FIELDS`."""
        first = self.configs[0]
        for config in self.configs:
            if not supports(config):
                raise ValueError(
                    f"BatchedDiscreteReinforce.env_id must have Discrete actions and a time limit, got "
                    f"{config.env_id!r}"
                )
            differ = [name for name in SHARED_FIELDS if getattr(config, name) != getattr(first, name)]
            if differ:
                raise ValueError(
                    f"BatchedDiscreteReinforce: runs of one batch must share {SHARED_FIELDS}, they differ in {differ}"
                )

    def _bind(self) -> None:
        """(Re)build the acting views and lane indices for the runs currently in the batch."""
        self.policy_layers = self.policy_net.views(self.acting)
        self.lanes = np.arange(len(self.run_id))

    def train(self, progress: bool = False) -> None:
        """Train until every run has spent its episode budget; the bar counts the slowest run's episodes."""
        most = int(self.budget.max())
        bar = tqdm(total=most, disable=not progress, desc=f"REINFORCE x{len(self.seeds)}")
        start = time.perf_counter()
        while len(self.run_id):
            if self.tick % _UNIFORM_BLOCK == 0:
                for k, rng in enumerate(self.action_rngs):
                    self.uniforms[k] = rng.random(_UNIFORM_BLOCK)
            logits = self.policy_net.forward(self.policy_layers, self.obs[:, None, :])[0][:, 0]
            if not np.isfinite(
                logits
            ).all():  # the single run's Generator.choice fails here on NaN probabilities
                bad = int(np.flatnonzero(~np.isfinite(logits).all(axis=1))[0])
                seed, episode = self.seeds[self.run_id[bad]], self.episode[bad]
                raise FloatingPointError(f"REINFORCE seed {seed}: non-finite logits in episode {episode}")
            action = categorical_sample(logits, self.uniforms[:, self.tick % _UNIFORM_BLOCK])
            self.obs_buffer[self.lanes, self.length] = self.obs
            self.action_buffer[self.lanes, self.length] = action
            next_obs, reward, terminated, truncated = self.env.step(action)
            self.reward_buffer[self.lanes, self.length] = reward
            self.total += reward
            self.length += 1
            self.obs = next_obs.astype(np.float64)
            self.run_steps += len(self.run_id)
            self.tick += 1
            ended = np.flatnonzero(terminated | truncated)
            if len(ended):
                wall = time.perf_counter() - start
                for k in ended.tolist():
                    self._update(k)
                self._end_episodes(ended, wall)
                if progress:
                    slowest = int(self.episode.min()) if len(self.run_id) else most
                    bar.update(slowest - bar.n)
        bar.close()

    def _update(self, k: int) -> None:
        """One REINFORCE step (and value step) of run ``k`` (a lane) on its episode that just ended."""
        config, length = self.configs[self.run_id[k]], int(self.length[k])
        obs = self.obs_buffer[k : k + 1, :length]
        returns = discounted_returns(self.reward_buffer[k, :length], config.gamma)
        block = self.block[k : k + 1]
        size = self.size if config.baseline == "learned" else self.policy_net.end
        grads = np.zeros((1, size))
        if config.baseline == "learned":
            value_layers = self.value_net.views(block[:, 0, self.policy_net.end :])
            values, inputs = self.value_net.forward(value_layers, obs)
            values = values[..., 0]
            # d/dV_t of torch's mse_loss(V, v) = mean_t (V_t - v_t)^2; the weights use V not differentiated
            grad_values = 2.0 * (values - returns) / length
            value_grads = self.value_net.views(grads[:, self.policy_net.end :])
            sequence_backward(value_layers, inputs, grad_values[..., None], value_grads)
            weights = returns - values[0]
        elif config.baseline == "standardized":
            weights = standardize(returns, config.standardize_eps)
        elif config.baseline == "constant":
            weights = returns - config.baseline_value
        else:
            weights = returns

        # loss = -(1/T) sum_t w_t log softmax(logits_t)[a_t], so d loss / d logits_t = -(w_t / T) (onehot_t - p_t)
        policy_layers = self.policy_net.views(block[:, 0, : self.policy_net.end])
        logits, inputs = self.policy_net.forward(policy_layers, obs)
        normalized = log_softmax(logits[0])
        steps = np.arange(length)
        actions = self.action_buffer[k, :length]
        loss = -(normalized[steps, actions] * weights).mean()
        if not np.isfinite(loss):
            seed, episode = self.seeds[self.run_id[k]], self.episode[k]
            raise FloatingPointError(f"REINFORCE seed {seed}: non-finite loss {loss} at episode {episode}")
        grad_logits = -np.exp(normalized)
        grad_logits[steps, actions] += 1.0
        grad_logits *= (-weights / length)[:, None]
        policy_grads = self.policy_net.views(grads[:, : self.policy_net.end])
        sequence_backward(policy_layers, inputs, grad_logits[None], policy_grads)

        self.adam_steps[k] += 1
        step = self.adam_steps[k : k + 1]
        part = block[:, :, :size]
        with np.errstate(over="ignore", invalid="ignore"):  # a diverging run is reported just below
            adam_step(
                part,
                grads,
                self.neg_lr[k : k + 1, :size],
                self.correction1[step],
                self.correction2_sqrt[step],
            )
        if not np.isfinite(part[:, 0]).all():
            seed, episode = self.seeds[self.run_id[k]], self.episode[k]
            raise FloatingPointError(f"REINFORCE seed {seed}: non-finite parameters after episode {episode}")
        self.acting[k] = self.block[k, 0, : self.policy_net.end]

    def _end_episodes(self, runs: np.ndarray, wall: float) -> None:
        """Log the ended episodes, reset their envs (each from its own generator) and retire spent runs."""
        ids, episode = self.run_id[runs], self.episode[runs]
        self.log_return[ids, episode] = self.total[runs]
        self.log_length[ids, episode] = self.length[runs]
        self.log_wall[ids, episode] = wall
        self.episode[runs] = episode + 1
        mask = np.zeros(len(self.run_id), dtype=bool)
        mask[runs] = True
        self.obs[runs] = self.env.reset(self.env_rngs, mask)[runs]
        self.total[runs], self.length[runs] = 0.0, 0
        finished = self.episode == self.budget
        if finished.any():
            self._retire(finished)

    def _retire(self, finished: np.ndarray) -> None:
        """Remove the runs that have spent their budget from the batch; the others keep stepping."""
        ids = self.run_id[finished]
        self.final_params[ids] = self.block[finished, 0]
        self.train_wall[ids] = self.log_wall[ids, self.episode[finished] - 1]
        keep = ~finished
        for name in self._PER_RUN:
            setattr(self, name, getattr(self, name)[keep])
        self.action_rngs = [rng for rng, kept in zip(self.action_rngs, keep, strict=True) if kept]
        self.env_rngs = [rng for rng, kept in zip(self.env_rngs, keep, strict=True) if kept]
        self.env.keep(keep)
        self._bind()

    # --- results ----------------------------------------------------------------------------------

    def policy_arrays(self, k: int) -> list[tuple[np.ndarray, np.ndarray]]:
        """Run ``k``'s final policy layers as torch-layout ``(weight, bias)`` arrays (after training)."""
        return self.policy_net.unload(self.final_params[k, : self.policy_net.end])

    def value_arrays(self, k: int) -> list[tuple[np.ndarray, np.ndarray]]:
        """Run ``k``'s final value layers (learned baseline) as torch-layout ``(weight, bias)`` arrays."""
        return self.value_net.unload(self.final_params[k, self.policy_net.end :])

    def policy(self, k: int) -> CategoricalMLPPolicy:
        """Run ``k``'s final policy as the torch module the single run trains."""
        config = self.configs[k]
        policy = CategoricalMLPPolicy(
            self.obs_dim, self.n_actions, config.hidden_sizes, config.init, np.random.default_rng(0)
        )
        linears = [m for m in policy.logits_net.net if isinstance(m, torch.nn.Linear)]
        with torch.no_grad():
            for linear, (weight, bias) in zip(linears, self.policy_arrays(k), strict=True):
                linear.weight.copy_(torch.from_numpy(weight))
                linear.bias.copy_(torch.from_numpy(bias))
        return policy

    def results(self) -> list[RunResult]:
        """One RunResult per run, in the order of the pairs, with its deterministic test episodes."""
        if len(self.run_id):
            raise RuntimeError("BatchedDiscreteReinforce.results(): training has not finished")
        out = []
        for k, (config, seed) in enumerate(zip(self.configs, self.seeds, strict=True)):
            start = time.perf_counter()
            scalars, test_table = run_tests(
                self.policy(k).act_deterministic, config.env_id, (), seed, config.test_episodes
            )
            scalars.update(train_wall_s=float(self.train_wall[k]), test_wall_s=time.perf_counter() - start)
            frame = episodes_frame(
                self.log_return[k, : config.episodes].tolist(),
                self.log_length[k, : config.episodes].tolist(),
                self.log_wall[k, : config.episodes].tolist(),
            )
            out.append(RunResult(frame, {"test": test_table}, scalars))
        return out
