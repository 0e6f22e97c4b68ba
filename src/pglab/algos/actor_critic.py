"""One-step actor-critic (episodic), Sutton & Barto 2nd ed. §13.5, as seed 004's Algorithm 2.

After every step, with ``delta = R + gamma * v(S') - v(S)`` (``v(S') = 0`` at a terminal state)::

    critic: one Adam step on  I * (R + gamma * v(S') - v(S))^2      (v(S') not differentiated)
    actor:  one Adam step on -I * delta * log pi(A|S)              (delta not differentiated)
    I <- gamma * I                                                  (I = 1 at the start of each episode)

The ``I`` factor is optional (``discount_updates``): seed 004's code multiplies *both* losses by it for CartPole
and Acrobot and drops it for LunarLander (reference lab_setups.md §2.2). The critic's loss is torch's
``mse_loss`` as in seed 004's code, whose gradient is ``2 delta grad v`` rather than Algorithm 2's ``delta grad v``
(Adam makes the factor nearly irrelevant). Seed 004 treats a time-limit truncation as terminal (``v(S') = 0``),
biased at the 500-step cap; ``bootstrap_truncated=True`` bootstraps instead.

Random streams as in :mod:`pglab.algos.reinforce`: ``init`` (actor layers, then critic layers), ``actions`` (one
draw per step), the env reset with ``seed`` then without, test episode ``i`` with ``eval_seed(seed, i)``.

``run_many`` / ``run_group`` train many runs at once with :class:`BatchedActorCritic` (every Discrete-action env;
Box-action envs one run at a time): the same algorithm and random streams, N runs in lockstep, on numpy twins of
the env for CartPole-v1 and Acrobot-v1 (about 12x the single run's env steps per second at N = 5) and on one
gymnasium env per run (:class:`GymLanes`) for the others, e.g. LunarLander-v3 (Box2D cannot be vectorised, the
policies and updates can: about 9x at N = 5; ``benchmarks/actor_critic_throughput.py``).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, fields
from functools import cache

import gymnasium as gym
import numpy as np
import torch
import torch.nn.functional as F
from gymnasium.utils import seeding
from tqdm.auto import tqdm

from pglab.algos.common.env import check_env_spaces
from pglab.algos.common.episodic import env_action, make_policy, obs_dim, run_generators
from pglab.algos.common.evaluation import run_tests
from pglab.envs.classic_batched import BatchedAcrobot, BatchedCartPole
from pglab.policies import INIT_SCHEMES, CategoricalMLPPolicy, GaussianMLPPolicy, ValueMLP, mlp_init_arrays
from pglab.results import RunResult, episodes_frame
from pglab.seeding import seed_everything
from pglab.validation import check_choice, check_int, check_real, check_seeds, check_widths


@dataclass(frozen=True)
class ActorCriticConfig:
    """One-step actor-critic; defaults are seed 004's CartPole setting (reference lab_setups.md §2.2)."""

    env_id: str = "CartPole-v1"
    """Gymnasium env id (seed 004: CartPole-v1, Acrobot-v1, LunarLander-v3); Box(k) actions get a Gaussian policy."""
    episodes: int = 700
    """Training episodes (seed 004: CartPole 700, Acrobot 250, LunarLander 5000)."""
    hidden_sizes: tuple[int, ...] = (128, 64)
    """Hidden widths of the actor MLP, ReLU (seed 004)."""
    value_hidden_sizes: tuple[int, ...] = (128, 64)
    """Hidden widths of the critic MLP, ReLU (seed 004)."""
    init: str = "uniform"
    """Init of both MLPs: ``uniform`` (torch Linear's default, as seed 004) or ``normal`` (N(0, 1), the lab's)."""
    learning_rate: float = 1e-4
    """Adam step size of the actor (seed 004, all envs)."""
    value_learning_rate: float = 1e-3
    """Adam step size of the critic (seed 004, all envs)."""
    gamma: float = 0.99
    """Discount factor (seed 004)."""
    discount_updates: bool = True
    """Multiply both losses by I = gamma^t (seed 004: True for CartPole and Acrobot, False for LunarLander)."""
    bootstrap_truncated: bool = False
    """Bootstrap v(S') when the time limit truncates (False: treat it as terminal, as seed 004's code)."""
    sigma: float = math.sqrt(5.0)
    """Standard deviation of a Gaussian policy (Box actions; the lab's variance 5), the initial one if learned."""
    learn_sigma: bool = False
    """Learn a state-independent log-std (Box actions only)."""
    test_episodes: int = 100
    """Deterministic test episodes after training (argmax or mean action)."""

    def __post_init__(self) -> None:
        name = type(self).__name__
        check_env_spaces(name, self.env_id, discrete_actions=True, unbounded_actions=True)
        check_int(name, "episodes", self.episodes, low=1)
        check_widths(name, "hidden_sizes", self.hidden_sizes)
        check_widths(name, "value_hidden_sizes", self.value_hidden_sizes)
        check_choice(name, "init", self.init, INIT_SCHEMES)
        check_real(name, "learning_rate", self.learning_rate, low=0, low_open=True)
        check_real(name, "value_learning_rate", self.value_learning_rate, low=0, low_open=True)
        check_real(name, "gamma", self.gamma, low=0, high=1)
        for flag in ("discount_updates", "bootstrap_truncated", "learn_sigma"):
            if not isinstance(getattr(self, flag), bool):
                raise TypeError(f"{name}.{flag} must be a bool, got {getattr(self, flag)!r}")
        check_real(name, "sigma", self.sigma, low=0, low_open=True)
        check_int(name, "test_episodes", self.test_episodes, low=0)

    def losses(self, log_prob, values, reward, terminal, discount) -> tuple[torch.Tensor, torch.Tensor]:
        """Critic and actor losses of one transition.

        ``log_prob`` is ``log pi(A|S)``, ``values`` is ``[v(S), v(S')]`` (both differentiable), ``terminal`` means
        ``v(S') = 0``, ``discount`` is the current I.
        """
        next_value = 0.0 if terminal else values[1].item()
        target = torch.tensor(reward + self.gamma * next_value, dtype=torch.float64)
        delta = target.item() - values[0].item()
        return discount * F.mse_loss(values[0], target), -discount * delta * log_prob

    def run(self, seed: int, progress: bool = False) -> RunResult:
        """Train one run from scratch with seed ``seed``, then test it deterministically."""
        seed_everything(seed)
        init_rng, action_rng = run_generators(seed)
        env = gym.make(self.env_id)
        policy = make_policy(env, self.hidden_sizes, self.init, self.sigma, self.learn_sigma, init_rng)
        value = ValueMLP(obs_dim(env), self.value_hidden_sizes, self.init, init_rng)
        # One Adam over both nets (a parameter group each, so each keeps its own step size; the update of every
        # parameter is that of a separate Adam) in torch's multi-tensor form: less Python overhead per step.
        groups = [
            {"params": policy.parameters(), "lr": self.learning_rate},
            {"params": value.parameters(), "lr": self.value_learning_rate},
        ]
        optimizer = torch.optim.Adam(groups, foreach=True)

        returns, lengths, walls = [], [], []
        start = time.perf_counter()
        obs, _ = env.reset(seed=seed)
        for episode in tqdm(range(self.episodes), disable=not progress, desc=f"actor-critic seed {seed}"):
            if episode:
                obs, _ = env.reset()
            discount, total, length, done = 1.0, 0.0, 0, False
            while not done:
                distribution = policy(torch.as_tensor(obs, dtype=torch.float64))
                action = policy.sample(distribution, action_rng)
                next_obs, reward, terminated, truncated, _ = env.step(env_action(env, action))
                terminal = terminated or (truncated and not self.bootstrap_truncated)
                values = value(torch.as_tensor(np.stack([obs, next_obs]), dtype=torch.float64))
                log_prob = policy.log_prob_of(distribution, torch.as_tensor(action))
                value_loss, policy_loss = self.losses(log_prob, values, float(reward), terminal, discount)
                loss = value_loss + policy_loss  # disjoint parameters: each net gets its own loss's gradient
                if not torch.isfinite(loss):
                    raise FloatingPointError(
                        f"actor-critic seed {seed}: non-finite loss at episode {episode}"
                    )
                optimizer.zero_grad()
                loss.backward()
                optimizer.step()
                if self.discount_updates:
                    discount *= self.gamma
                obs, total, length = next_obs, total + float(reward), length + 1
                done = terminated or truncated
            returns.append(total)
            lengths.append(length)
            walls.append(time.perf_counter() - start)
        env.close()
        train_wall = time.perf_counter() - start

        scalars, test_table = run_tests(
            lambda o: env_action(env, policy.act_deterministic(o)), self.env_id, (), seed, self.test_episodes
        )
        scalars.update(train_wall_s=train_wall, test_wall_s=time.perf_counter() - start - train_wall)
        if isinstance(policy, GaussianMLPPolicy):
            scalars["final_sigma"] = float(policy.std()[0].detach())
        return RunResult(episodes_frame(returns, lengths, walls), {"test": test_table}, scalars)

    def run_many(self, seeds: list[int], progress: bool = False) -> list[RunResult]:
        """``[self.run(s) for s in seeds]``, trained together by the batched engine where it applies."""
        return run_batched([(self, seed) for seed in check_seeds(seeds)], progress=progress)

    @staticmethod
    def run_group(pairs: list[tuple[ActorCriticConfig, int]], progress: bool = False) -> list[RunResult]:
        """Train many ``(config, seed)`` pairs, batching those the engine can run together (see ``run_batched``)."""
        return run_batched(pairs, progress=progress)


# --------------------------------------------------------------------------------------------------
# The batched engine: N runs in lockstep (numpy twins of the env, or one gymnasium env per run), hand-written
# backprop, float64
# --------------------------------------------------------------------------------------------------
# Every run takes one env step and one update per tick, so all runs in the batch advance together: one
# vectorised forward, sample, env step, backward and Adam step for all of them. A run whose episode ends is
# reset at once (its own env generator, as ``env.reset()``), and leaves the batch when its budget is spent.
#
# Same algorithm as ``ActorCriticConfig.run``: the same initial parameters (``mlp_init_arrays`` from the
# ``init`` stream), the same action uniforms (``Generator.choice(n, p)`` draws one ``random()`` per step and
# returns the first index whose normalised cumulative probability exceeds it; the engine draws the uniforms in
# blocks, which leaves the sequence unchanged), the same env (twins equal gymnasium step for step, see
# ``tests/test_classic_batched.py``; :class:`GymLanes` is gymnasium's env itself), the same losses and gradients, and torch's Adam (its fused kernel, which
# ``torch.optim.Adam(fused=True)`` runs: the same formulas as ``run``'s ``foreach`` Adam), all in float64.
# What differs is rounding: numpy's matmul and exp against torch's kernels, the fused against the foreach Adam,
# about 1e-16 relative per operation. Measured (tests/test_actor_critic_batched.py): parameters within 1e-15
# (CartPole) to 1e-13 (Acrobot) of the single run's after 20 episodes, episode returns and test episodes
# identical. Over a long run, rounding may eventually flip one sampled action, after which the two runs are
# two samples of the same algorithm. Every operation is row-wise (Adam gets one tensor per run), so a run's
# numbers do not depend on the other runs of its batch (tested bitwise).

#: The envs the engine simulates: gymnasium id -> numpy twin (same physics, float32 observations). Any other
#: Discrete-action env runs on :class:`GymLanes` (one gymnasium env per run; slower per step than a twin).
BATCHED_ENVS = {"CartPole-v1": BatchedCartPole, "Acrobot-v1": BatchedAcrobot}
#: Fields that may differ between the runs of one batch (everything else must be equal).
PER_RUN_FIELDS = ("episodes", "test_episodes")
#: Action uniforms are drawn this many steps ahead per run.
_UNIFORM_BLOCK = 1024


@cache
def _action_space(env_id: str) -> gym.Space:
    """The action space of ``gym.make(env_id)`` (made once per id)."""
    env = gym.make(env_id)
    space = env.action_space
    env.close()
    return space


def supports_batched(config: ActorCriticConfig) -> bool:
    """Whether the batched engine can train ``config``: a Discrete-action env (a numpy twin or :class:`GymLanes`)."""
    return isinstance(config, ActorCriticConfig) and isinstance(
        _action_space(config.env_id), gym.spaces.Discrete
    )


class GymLanes:
    """One gymnasium env per run, behind the interface the engine uses of a numpy twin (``BatchedCartPole``).

    Lane ``i`` is ``gym.make(env_id)`` (its TimeLimit included) whose generator is the engine's ``rngs[i]``:
    the engine passes ``seeding.np_random(seed)[0]``, which is what ``env.reset(seed=seed)`` installs, and the
    same generator object on every later reset, as ``env.reset()`` continues it. So lane ``i`` replays the
    single run's env exactly. The passive env checker is off (it only validates; it changes no number).
    """

    def __init__(self, env_id: str, n_envs: int) -> None:
        self.envs = [gym.make(env_id, disable_env_checker=True) for _ in range(n_envs)]
        space = self.envs[0].observation_space  # its dtype, so observations reach the engine unrounded
        self.obs = np.zeros((n_envs, *space.shape), dtype=space.dtype)

    def reset(self, rngs: list[np.random.Generator], mask: np.ndarray | None = None) -> np.ndarray:
        """Restart the lanes where ``mask`` (all if None), lane ``i`` drawing from ``rngs[i]``; return all obs."""
        which = range(len(self.envs)) if mask is None else np.flatnonzero(mask).tolist()
        for i in which:
            self.envs[i].unwrapped.np_random = rngs[i]
            self.obs[i] = self.envs[i].reset()[0]
        return self.obs.copy()

    def step(self, action: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Step every lane with its action; ``(obs, reward, terminated, truncated)``, one row per lane."""
        n = len(self.envs)
        reward, terminated, truncated = np.zeros(n), np.zeros(n, dtype=bool), np.zeros(n, dtype=bool)
        for i, (env, a) in enumerate(zip(self.envs, action.tolist(), strict=True)):
            self.obs[i], reward[i], terminated[i], truncated[i], _ = env.step(a)
        return self.obs.copy(), reward, terminated, truncated

    def keep(self, mask: np.ndarray) -> None:
        """Close and drop the lanes where ``mask`` is False (runs that finished); the others are unchanged."""
        for env, kept in zip(self.envs, mask, strict=True):
            if not kept:
                env.close()
        self.envs = [env for env, kept in zip(self.envs, mask, strict=True) if kept]
        self.obs = self.obs[mask]


def batch_key(config: ActorCriticConfig) -> tuple:
    """Configs with equal keys can share one batch (they differ at most in :data:`PER_RUN_FIELDS`)."""
    return tuple(getattr(config, f.name) for f in fields(config) if f.name not in PER_RUN_FIELDS)


def run_batched(pairs: list[tuple[ActorCriticConfig, int]], progress: bool = False) -> list[RunResult]:
    """Train every ``(config, seed)`` pair and return the results in the order of ``pairs``.

    Pairs the engine supports (Discrete actions) are grouped by :func:`batch_key` and each group is trained as
    one batch; any other pair (Box actions) runs ``config.run(seed)``.
    """
    pairs = list(pairs)
    for config, _ in pairs:
        if not isinstance(config, ActorCriticConfig):
            raise TypeError(
                f"run_batched takes (ActorCriticConfig, seed) pairs, got a {type(config).__name__}"
            )
    seeds = check_seeds([seed for _, seed in pairs])
    results: list[RunResult | None] = [None] * len(pairs)
    groups: dict[tuple, list[int]] = {}
    for i, (config, seed) in enumerate(zip((c for c, _ in pairs), seeds, strict=True)):
        if supports_batched(config):
            groups.setdefault(batch_key(config), []).append(i)
        else:
            results[i] = config.run(seed, progress=progress)
    for indices in groups.values():
        batch = BatchedActorCritic([(pairs[i][0], seeds[i]) for i in indices])
        batch.train(progress=progress)
        for i, result in zip(indices, batch.results(), strict=True):
            results[i] = result
    return results


class BatchedMLP:
    """Where an MLP ``sizes[0] -> ... -> sizes[-1]`` (ReLU between layers) lives in a flat ``(n, D)`` array.

    Layer ``l`` is ``W_l`` ``(in, out)`` (torch's ``weight`` transposed, row-major) followed by ``b_l``; one row
    per run. The forward and backward passes are written out for all runs at once (checked against torch's
    autograd by the batch-equals-single tests).
    """

    def __init__(self, sizes: tuple[int, ...]) -> None:
        self.sizes = sizes
        self.offsets = [0]
        for fan_in, fan_out in zip(sizes[:-1], sizes[1:], strict=True):
            self.offsets.append(self.offsets[-1] + (fan_in + 1) * fan_out)
        self.end = self.offsets[-1]

    def views(self, flat: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
        """``[(W (n, in, out), b (n, out)), ...]`` views into ``flat`` ``(n, D)``."""
        layers = []
        for k, (fan_in, fan_out) in enumerate(zip(self.sizes[:-1], self.sizes[1:], strict=True)):
            first, mid = self.offsets[k], self.offsets[k] + fan_in * fan_out
            layers.append((flat[:, first:mid].reshape(-1, fan_in, fan_out), flat[:, mid : mid + fan_out]))
        return layers

    def load(self, row: np.ndarray, layers: list[tuple[np.ndarray, np.ndarray]]) -> None:
        """Write torch-layout ``[(weight (out, in), bias (out,)), ...]`` into one run's ``row`` ``(D,)``."""
        for (weight, bias), (w, b) in zip(layers, self.views(row[None]), strict=True):
            w[0], b[0] = weight.T, bias

    def unload(self, row: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
        """Inverse of :meth:`load`: torch-layout copies of the layers in ``row``."""
        return [(w[0].T.copy(), b[0].copy()) for w, b in self.views(row[None])]

    @staticmethod
    def forward(layers, x: np.ndarray) -> tuple[np.ndarray, list[np.ndarray]]:
        """Outputs ``(n, B, out)`` of each run's MLP at its inputs ``x`` ``(n, B, in)``, and every layer's input."""
        inputs = [x]
        for k, (w, b) in enumerate(layers):
            out = np.matmul(inputs[-1], w)
            out += b[:, None, :]
            if k == len(layers) - 1:
                return out, inputs
            inputs.append(np.maximum(out, 0.0, out=out))
        raise AssertionError("an MLP has at least one layer")

    @staticmethod
    def backward(layers, inputs: list[np.ndarray], grad_out: np.ndarray, grads) -> None:
        """Write the gradient of ``grad_out . output`` at one input per run wrt every layer into the views ``grads``.

        ``inputs`` are each layer's input ``(n, in)``, ``grad_out`` is ``(n, out)``; the ReLU's derivative is 1
        where its output is > 0 (torch's convention).
        """
        delta = grad_out
        for k in range(len(layers) - 1, -1, -1):
            grad_w, grad_b = grads[k]
            np.multiply(inputs[k][:, :, None], delta[:, None, :], out=grad_w)
            grad_b[...] = delta
            if k:
                delta = np.matmul(layers[k][0], delta[:, :, None])[:, :, 0]
                delta *= inputs[k] > 0.0


class BatchedActorCritic:
    """N one-step actor-critic runs (``(config, seed)`` pairs of one :func:`batch_key`) trained in lockstep.

    ``train()``, then ``results()``. ``run_steps`` counts the environment steps of all runs so far.
    """

    #: Per-run arrays (first axis: the runs still training), compacted when runs finish.
    _PER_RUN = (
        "run_id", "budget", "actor_params", "critic_params", "actor_grads", "critic_grads", "actor_exp_avg",
        "critic_exp_avg", "actor_exp_avg_sq", "critic_exp_avg_sq", "uniforms", "obs", "discount", "total",
        "length", "episode",
    )  # fmt: skip

    def __init__(self, pairs: list[tuple[ActorCriticConfig, int]]) -> None:
        if not pairs:
            raise ValueError("BatchedActorCritic needs at least one (config, seed) pair, got none")
        self.configs = [config for config, _ in pairs]
        self.seeds = check_seeds([seed for _, seed in pairs])
        first = self.configs[0]
        for config in self.configs:
            if not supports_batched(config):
                raise ValueError(
                    f"BatchedActorCritic.env_id must have Discrete actions, got {config.env_id!r} "
                    f"({_action_space(config.env_id)})"
                )
            if batch_key(config) != batch_key(first):
                differ = [
                    f.name
                    for f in fields(config)
                    if f.name not in PER_RUN_FIELDS and getattr(config, f.name) != getattr(first, f.name)
                ]
                raise ValueError(
                    f"BatchedActorCritic: runs of one batch may differ only in {PER_RUN_FIELDS}, not {differ}"
                )
        self.config = first
        n = len(self.seeds)
        spec = gym.spec(first.env_id)
        probe = gym.make(first.env_id)
        self.obs_dim, self.n_actions = obs_dim(probe), int(probe.action_space.n)
        probe.close()
        twin = BATCHED_ENVS.get(first.env_id)
        self.env = twin(n, max_episode_steps=spec.max_episode_steps) if twin else GymLanes(first.env_id, n)
        self.actor = BatchedMLP((self.obs_dim, *first.hidden_sizes, self.n_actions))
        self.critic = BatchedMLP((self.obs_dim, *first.value_hidden_sizes, 1))

        self.run_id = np.arange(n)
        self.budget = np.array([config.episodes for config in self.configs])
        self.actor_params, self.critic_params = np.zeros((n, self.actor.end)), np.zeros((n, self.critic.end))
        self.action_rngs, self.env_rngs = [], []
        for k, seed in enumerate(self.seeds):
            init_rng, action_rng = run_generators(seed)
            self.actor.load(self.actor_params[k], mlp_init_arrays(self.actor.sizes, first.init, init_rng))
            self.critic.load(self.critic_params[k], mlp_init_arrays(self.critic.sizes, first.init, init_rng))
            self.action_rngs.append(action_rng)
            self.env_rngs.append(seeding.np_random(seed)[0])  # as env.reset(seed=seed), then env.reset()
        for net in ("actor", "critic"):  # gradients and Adam moments, shaped like the parameters
            for part in ("grads", "exp_avg", "exp_avg_sq"):
                setattr(self, f"{net}_{part}", np.zeros_like(getattr(self, f"{net}_params")))
        self.adam_step = torch.zeros(
            (), dtype=torch.float32
        )  # torch's float32 step count, shared by all runs
        self.uniforms = np.zeros((n, _UNIFORM_BLOCK))
        self.obs = self.env.reset(self.env_rngs).astype(np.float64)
        self.discount, self.total = np.ones(n), np.zeros(n)
        self.length, self.episode = np.zeros(n, dtype=np.int64), np.zeros(n, dtype=np.int64)
        self.tick, self.run_steps = 0, 0
        # Logs (indexed by run id) and the finished runs' final parameters.
        self.log_return = np.zeros((n, int(self.budget.max())))
        self.log_length = np.zeros((n, int(self.budget.max())), dtype=np.int64)
        self.log_wall = np.zeros((n, int(self.budget.max())))
        self.final_actor, self.final_critic = (
            np.zeros_like(self.actor_params),
            np.zeros_like(self.critic_params),
        )
        self.train_wall = np.zeros(n)
        self._bind()

    def _bind(self) -> None:
        """(Re)build the layer views and the Adam tensors of the runs currently in the batch."""
        self.actor_layers = self.actor.views(self.actor_params)
        self.critic_layers = self.critic.views(self.critic_params)
        self.actor_grad_layers = self.actor.views(self.actor_grads)
        self.critic_grad_layers = self.critic.views(self.critic_grads)
        # A (D,) row tensor per run: the kernel's vector/remainder split then depends on D only, not on n, so a
        # run's numbers do not depend on the batch it is in (tested bitwise).
        self.adam_tensors = [
            [
                list(torch.from_numpy(getattr(self, f"{net}_{part}")))
                for part in ("params", "grads", "exp_avg", "exp_avg_sq")
            ]
            for net in ("actor", "critic")
        ]

    def _adam(self) -> None:
        """One Adam step of every run, with torch's fused Adam kernel (what ``torch.optim.Adam(fused=True)`` runs).

        Each run's parameters, gradients and moments are rows of ``(n, D)`` arrays, shared with the tensors; every
        run in the batch has taken the same number of steps (one per tick), so one step counter serves all. One
        pass over memory (``foreach`` takes a dozen).
        """
        self.adam_step += 1
        steps = [self.adam_step] * len(self.run_id)
        for (params, grads, exp_avg, exp_avg_sq), lr in zip(
            self.adam_tensors, (self.config.learning_rate, self.config.value_learning_rate), strict=True
        ):
            torch._fused_adam_(
                params, grads, exp_avg, exp_avg_sq, [], steps,
                lr=lr, beta1=0.9, beta2=0.999, weight_decay=0.0, eps=1e-8, amsgrad=False, maximize=False,
            )  # fmt: skip

    def train(self, progress: bool = False, max_seconds: float | None = None) -> None:
        """Train until every run has spent its episode budget (or ``max_seconds`` passed: for benchmarks).

        Subnormal floats are flushed to zero while training (``torch.set_flush_denormal``, which also sets the
        CPU flags numpy runs under; restored to the default, off, afterwards). The Adam moments of a ReLU unit
        that never fires decay geometrically (0.9 per step) into the subnormal range after ~7,000 steps, where
        every operation costs ~100 cycles: without the flush the engine runs 2.5x slower by tick 12,000. A
        moment below 2.2e-308 moves no parameter (its Adam step is below half an ulp), so nothing else changes.
        """
        bar = tqdm(
            total=int(self.budget.sum()), disable=not progress, desc=f"actor-critic x{len(self.seeds)}"
        )
        start = time.perf_counter()
        torch.set_flush_denormal(True)
        try:
            while len(self.run_id):
                if self.tick % _UNIFORM_BLOCK == 0:
                    for k, rng in enumerate(self.action_rngs):
                        self.uniforms[k] = rng.random(_UNIFORM_BLOCK)
                ended = self._step(self.uniforms[:, self.tick % _UNIFORM_BLOCK])
                self.tick += 1
                if ended.any():
                    self._end_episodes(np.flatnonzero(ended), time.perf_counter() - start)
                    bar.update(int(ended.sum()))
                    if max_seconds is not None and time.perf_counter() - start > max_seconds:
                        break
        finally:
            torch.set_flush_denormal(False)
            bar.close()

    def _step(self, uniforms: np.ndarray) -> np.ndarray:
        """One env step and one actor-critic update of every run; returns which runs' episodes ended."""
        config, obs, actor, critic = self.config, self.obs, self.actor_layers, self.critic_layers
        logits, actor_inputs = self.actor.forward(actor, obs[:, None, :])
        logits = logits[:, 0]
        # torch's Categorical(logits=...): logits - logsumexp(logits), probs = softmax of those
        peak = logits.max(axis=1, keepdims=True)
        normalized = logits - (np.log(np.exp(logits - peak).sum(axis=1, keepdims=True)) + peak)
        probs = np.exp(normalized - normalized.max(axis=1, keepdims=True))
        probs /= probs.sum(axis=1, keepdims=True)
        cdf = np.cumsum(probs, axis=1)
        cdf /= cdf[:, -1:]
        action = (cdf <= uniforms[:, None]).sum(axis=1)  # Generator.choice: cdf.searchsorted(u, side="right")

        next_obs32, reward, terminated, truncated = self.env.step(action)
        next_obs = next_obs32.astype(np.float64)
        values, critic_inputs = self.critic.forward(critic, np.stack([obs, next_obs], axis=1))
        value, next_value = values[:, 0, 0], values[:, 1, 0]
        terminal = terminated | (truncated & (not config.bootstrap_truncated))
        target = reward + config.gamma * np.where(terminal, 0.0, next_value)
        delta = target - value
        rows = np.arange(len(action))
        log_prob = normalized[rows, action]
        loss = self.discount * (value - target) ** 2 + (-self.discount * delta) * log_prob
        if not np.isfinite(loss).all():
            bad = int(np.flatnonzero(~np.isfinite(loss))[0])
            seed, episode = self.seeds[self.run_id[bad]], self.episode[bad]
            raise FloatingPointError(f"actor-critic seed {seed}: non-finite loss at episode {episode}")

        # critic: d/dv(S) of I * mse_loss(v(S), target); actor: d/dlogits of -I * delta * log softmax(logits)[A]
        grad_value = 2.0 * (value - target) * self.discount
        grad_logits = -probs
        grad_logits[rows, action] += 1.0
        grad_logits *= ((-self.discount) * delta)[:, None]
        self.actor.backward(actor, [x[:, 0] for x in actor_inputs], grad_logits, self.actor_grad_layers)
        critic_row = [x[:, 0] for x in critic_inputs]  # at S only: v(S') is not differentiated
        self.critic.backward(critic, critic_row, grad_value[:, None], self.critic_grad_layers)
        self._adam()

        if config.discount_updates:
            self.discount *= config.gamma
        self.obs = next_obs
        self.total += reward
        self.length += 1
        self.run_steps += len(action)
        return terminated | truncated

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
        self.discount[runs], self.total[runs], self.length[runs] = 1.0, 0.0, 0
        finished = self.episode == self.budget
        if finished.any():
            self._retire(finished)

    def _retire(self, finished: np.ndarray) -> None:
        """Remove the runs that have spent their budget from the batch; the others keep stepping."""
        ids = self.run_id[finished]
        self.final_actor[ids] = self.actor_params[finished]
        self.final_critic[ids] = self.critic_params[finished]
        self.train_wall[ids] = self.log_wall[ids, self.episode[finished] - 1]
        keep = ~finished
        for name in self._PER_RUN:
            setattr(self, name, getattr(self, name)[keep])
        self.action_rngs = [rng for rng, kept in zip(self.action_rngs, keep, strict=True) if kept]
        self.env_rngs = [rng for rng, kept in zip(self.env_rngs, keep, strict=True) if kept]
        self.env.keep(keep)
        self._bind()

    def policy(self, k: int) -> CategoricalMLPPolicy:
        """Run ``k``'s final policy as the torch module ``run`` trains (after training)."""
        policy = CategoricalMLPPolicy(
            self.obs_dim, self.n_actions, self.config.hidden_sizes, self.config.init, np.random.default_rng(0)
        )
        linears = [m for m in policy.logits_net.net if isinstance(m, torch.nn.Linear)]
        with torch.no_grad():
            for linear, (weight, bias) in zip(linears, self.actor.unload(self.final_actor[k]), strict=True):
                linear.weight.copy_(torch.from_numpy(weight))
                linear.bias.copy_(torch.from_numpy(bias))
        return policy

    def results(self) -> list[RunResult]:
        """One RunResult per run, in the order of the pairs, with its deterministic test episodes."""
        if len(self.run_id):
            raise RuntimeError("BatchedActorCritic.results(): training has not finished")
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
