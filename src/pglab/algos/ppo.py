"""Proximal Policy Optimization (Schulman et al. 2017), readable top to bottom, in numpy.

The algorithm, network and defaults are those of Stable-Baselines3's ``PPO("MlpPolicy", env)`` (SB3
``ppo/ppo.py``, ``common/policies.py``), so pglab's PPO and SB3's can be compared at identical
hyperparameters: separate 64-64 tanh MLPs for the policy and the value, orthogonal init (gains √2, 0.01, 1),
one Adam (eps 1e-5) over both, clipped surrogate, GAE(λ), per-minibatch advantage normalisation, unclipped
MSE value loss, entropy bonus, global gradient-norm clipping, ``n_epochs`` shuffled passes per rollout.
Gaussian policies have a state-independent learned log-std; their samples are unbounded, clipped to the Box
only when sent to the env, and the buffer keeps the unclipped action and its log-prob (as SB3).
A time limit (``truncated``) is not a failure: the value of the final observation is bootstrapped.

Why numpy with hand-written gradients: the networks are tiny (about 9k parameters), so torch's fixed cost per
operation (~10 µs; ~100 operations per minibatch update, a dozen per env step) dwarfs the arithmetic, while a
numpy operation on arrays this small costs ~1 µs. Per env step only the policy net runs (values come in one
batch after the rollout) and sampling noise is drawn once per rollout. At identical hyperparameters this trains
about 10x faster than SB3 on CartPole-v1 (``benchmarks/ppo_speed.py``). Every gradient below is checked
against torch autograd, and one full update against SB3's ``PPO.train``, in ``tests/test_ppo.py``.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
import pandas as pd
from gymnasium import spaces

from pglab.algos.common.env import check_env_spaces, make_env
from pglab.algos.common.evaluation import run_tests
from pglab.algos.common.gae import compute_gae
from pglab.results import RunResult, episodes_frame
from pglab.seeding import seed_everything
from pglab.validation import check_env_kwargs, check_int, check_real, check_widths

# ---------------------------------------------------------------------------------------------------------
# Config


@dataclass(frozen=True)
class PPOConfig:
    """pglab's PPO. Defaults are Stable-Baselines3 2.x ``PPO`` defaults (= seed 002 Table 1 for PPO)."""

    env_id: str = "pglab/ContinuousCartPole-v0"
    """Gymnasium id (Box observations; Discrete or Box actions). Default: the lab's env (seeds 001, 002)."""
    env_kwargs: tuple = ()
    """Keyword arguments for ``gym.make`` as (name, value) pairs, e.g. ``(("action_bound", None),)``."""
    total_timesteps: int = 50_000
    """Training budget in env steps, rounded up to whole rollouts as SB3 does (seed 001: 50k for PPO/SAC)."""
    n_envs: int = 1
    """Parallel envs per rollout (SB3 default with an env instance: 1)."""
    learning_rate: float = 3e-4
    """Adam step size, constant (SB3 default; seed 002 Table 1)."""
    n_steps: int = 2048
    """Env steps per env per rollout (SB3 default; seed 002 Table 1)."""
    batch_size: int = 64
    """Minibatch size; the last minibatch of an epoch is smaller if it does not divide the rollout (SB3)."""
    n_epochs: int = 10
    """Shuffled passes over each rollout (SB3 default)."""
    gamma: float = 0.99
    """Discount factor (SB3 default; seed 002 Table 1)."""
    gae_lambda: float = 0.95
    """GAE λ (SB3 default; seed 002 Table 1)."""
    clip_range: float = 0.2
    """Surrogate clip ε: the ratio is clipped to [1-ε, 1+ε] (SB3 default)."""
    normalize_advantage: bool = True
    """Standardise advantages within each minibatch (SB3 default)."""
    ent_coef: float = 0.0
    """Weight of the entropy bonus (SB3 default)."""
    vf_coef: float = 0.5
    """Weight of the value loss (SB3 default)."""
    max_grad_norm: float = 0.5
    """Global gradient-norm clip (SB3 default)."""
    hidden_sizes: tuple = (64, 64)
    """Hidden sizes of both the policy and the value MLP, tanh activations (SB3 MlpPolicy default)."""
    log_std_init: float = 0.0
    """Initial log-std of Gaussian policies, i.e. std 1 (SB3 default)."""
    adam_eps: float = 1e-5
    """Adam ε (SB3 ActorCriticPolicy sets 1e-5 instead of torch's 1e-8)."""
    test_episodes: int = 100
    """Deterministic test episodes after training, on a separate env (seeds 001, 002: 100)."""

    def __post_init__(self) -> None:
        owner = type(self).__name__
        check_env_kwargs(owner, self.env_kwargs)
        for name, low in [("total_timesteps", 1), ("n_envs", 1), ("n_steps", 1), ("n_epochs", 1)]:
            check_int(owner, name, getattr(self, name), low)
        check_int(owner, "batch_size", self.batch_size, 2 if self.normalize_advantage else 1)
        check_int(owner, "test_episodes", self.test_episodes, 1)
        check_real(owner, "learning_rate", self.learning_rate, 0.0, low_open=True)
        check_real(owner, "gamma", self.gamma, 0.0, 1.0)
        check_real(owner, "gae_lambda", self.gae_lambda, 0.0, 1.0)
        check_real(owner, "clip_range", self.clip_range, 0.0, low_open=True)
        check_real(owner, "ent_coef", self.ent_coef)
        check_real(owner, "vf_coef", self.vf_coef, 0.0)
        check_real(owner, "max_grad_norm", self.max_grad_norm, 0.0, low_open=True)
        check_real(owner, "log_std_init", self.log_std_init)
        check_real(owner, "adam_eps", self.adam_eps, 0.0, low_open=True)
        if not isinstance(self.normalize_advantage, bool):
            raise TypeError(f"{owner}.normalize_advantage must be a bool, got {self.normalize_advantage!r}")
        check_widths(owner, "hidden_sizes", self.hidden_sizes, allow_empty=True)
        if self.normalize_advantage and self.n_steps * self.n_envs < 2:
            raise ValueError(f"{owner}: n_steps * n_envs must be >= 2 to normalise advantages, got 1")
        if self.batch_size > self.n_steps * self.n_envs:
            raise ValueError(
                f"{owner}.batch_size must be <= n_steps * n_envs = {self.n_steps * self.n_envs} (one rollout),"
                f" got {self.batch_size}"
            )
        check_env_spaces(owner, self.env_id, self.env_kwargs, discrete_actions=True, unbounded_actions=True)

    def run(self, seed: int, progress: bool = False) -> RunResult:
        """Train one run from scratch with ``seed``, then test it; see :func:`train`."""
        return train(self, seed, progress)


# ---------------------------------------------------------------------------------------------------------
# Networks: MLPs whose weights are views into one flat float32 vector (so clipping and Adam are 1 array op)


def orthogonal(n_in: int, n_out: int, gain: float, rng: np.random.Generator) -> np.ndarray:
    """An (n_in, n_out) matrix with orthonormal rows or columns times ``gain`` (torch's ``orthogonal_``)."""
    a = rng.standard_normal((max(n_in, n_out), min(n_in, n_out)))
    q, r = np.linalg.qr(a)
    q *= np.sign(np.diag(r))
    return gain * (q if n_in >= n_out else q.T)


def mlp_shapes(sizes: list[int]) -> list[tuple[int, ...]]:
    """Parameter shapes [W1 (in, h1), b1 (h1,), ..., W_L, b_L] of an MLP with layer widths ``sizes``."""
    return [
        shape
        for n_in, n_out in zip(sizes[:-1], sizes[1:], strict=True)
        for shape in ((n_in, n_out), (n_out,))
    ]


def split_views(flat: np.ndarray, shapes: list[tuple[int, ...]]) -> list[np.ndarray]:
    """Reshaped views of consecutive slices of ``flat``, one per shape."""
    ends = np.cumsum([math.prod(s) for s in shapes])
    return [flat[end - math.prod(s) : end].reshape(s) for s, end in zip(shapes, ends, strict=True)]


class MLP:
    """x → tanh(x W₁ + b₁) → … → h W_L + b_L, with hand-written backprop."""

    def __init__(self, params: list[np.ndarray], grads: list[np.ndarray]):
        self.W, self.b = params[0::2], params[1::2]
        self.gW, self.gb = grads[0::2], grads[1::2]

    def forward(self, x: np.ndarray) -> tuple[np.ndarray, list[np.ndarray]]:
        """Output and the hidden activations (kept for :meth:`backward`)."""
        hidden = []
        for W, b in zip(self.W[:-1], self.b[:-1], strict=True):
            x = np.tanh(x @ W + b)
            hidden.append(x)
        return x @ self.W[-1] + self.b[-1], hidden

    def backward(self, x: np.ndarray, hidden: list[np.ndarray], g_out: np.ndarray) -> None:
        """Write d loss / d (W, b) into the gradient views, given the input, activations and d loss / d output."""
        inputs = [x, *hidden]
        g = g_out
        for k in reversed(range(len(self.W))):
            np.matmul(inputs[k].T, g, out=self.gW[k])
            np.sum(g, axis=0, out=self.gb[k])
            if k:
                g = (g @ self.W[k].T) * (1.0 - inputs[k] ** 2)  # tanh'(z) = 1 - tanh(z)²


# ---------------------------------------------------------------------------------------------------------
# Action distributions: sampling, log-prob, entropy and their gradients


class CategoricalHead:
    """π(a|s) = softmax(logits) over Discrete(n) (SB3's CategoricalDistribution)."""

    def __init__(self, n: int):
        self.n_out = n

    def noise(self, rng: np.random.Generator, shape: tuple[int, ...]) -> np.ndarray:
        """Standard Gumbel noise for :meth:`sample`, drawn once per rollout (one numpy call, not one per step)."""
        return rng.gumbel(size=(*shape, self.n_out)).astype(np.float32)

    def sample(self, logits: np.ndarray, noise: np.ndarray) -> np.ndarray:
        """One action per row: argmax(logits + Gumbel noise) ~ softmax(logits) (the Gumbel-max trick)."""
        return (logits + noise).argmax(axis=1)

    def mode(self, logits: np.ndarray) -> np.ndarray:
        return logits.argmax(axis=1)

    def to_env(self, actions: np.ndarray) -> np.ndarray:
        return actions

    def log_prob_entropy(self, logits: np.ndarray, actions: np.ndarray):
        """log π(a|s), H[π(·|s)] per row, and a cache for :meth:`backward`."""
        shifted = logits - logits.max(axis=1, keepdims=True)
        log_p = shifted - np.log(np.exp(shifted).sum(axis=1, keepdims=True))
        p = np.exp(log_p)
        rows = np.arange(len(actions))
        entropy = -(p * log_p).sum(axis=1)
        return log_p[rows, actions], entropy, (rows, actions, p, log_p, entropy)

    def backward(self, cache, g_log_prob: np.ndarray, g_entropy: np.ndarray) -> np.ndarray:
        """d loss / d logits from d loss / d log π(a|s) and d loss / d H (per row)."""
        rows, actions, p, log_p, entropy = cache
        g = -p * g_log_prob[:, None]  # d log π(a) / d z = onehot(a) - p
        g[rows, actions] += g_log_prob
        g -= (g_entropy[:, None] * p) * (log_p + entropy[:, None])  # d H / d z = -p (log p + H)
        return g


class GaussianHead:
    """N(mean(s), diag(exp(log_std)²)) with a state-independent learned log-std (SB3's DiagGaussianDistribution).

    Samples are unbounded; :meth:`to_env` clips them to the Box, the rollout keeps the unclipped action.
    """

    def __init__(self, log_std: np.ndarray, g_log_std: np.ndarray, low: np.ndarray, high: np.ndarray):
        self.log_std, self.g_log_std = log_std, g_log_std
        self.low, self.high = low, high
        self.n_out = len(log_std)

    def noise(self, rng: np.random.Generator, shape: tuple[int, ...]) -> np.ndarray:
        """σ ε with ε ~ N(0, I), drawn once per rollout (σ does not change during a rollout)."""
        return np.exp(self.log_std) * rng.standard_normal((*shape, self.n_out), dtype=np.float32)

    def sample(self, mean: np.ndarray, noise: np.ndarray) -> np.ndarray:
        return mean + noise

    def mode(self, mean: np.ndarray) -> np.ndarray:
        return mean

    def to_env(self, actions: np.ndarray) -> np.ndarray:
        return np.clip(actions, self.low, self.high)

    def log_prob_entropy(self, mean: np.ndarray, actions: np.ndarray):
        """log π(a|s), H[π(·|s)] per row (summed over action dims), and a cache for :meth:`backward`."""
        z = (actions - mean) / np.exp(self.log_std)
        log_prob = (-0.5 * z**2 - self.log_std - 0.5 * math.log(2 * math.pi)).sum(axis=1)
        entropy = np.full(len(mean), (0.5 + 0.5 * math.log(2 * math.pi) + self.log_std).sum(), np.float32)
        return log_prob, entropy, z

    def backward(self, z: np.ndarray, g_log_prob: np.ndarray, g_entropy: np.ndarray) -> np.ndarray:
        """d loss / d mean; writes d loss / d log_std (d log π / d log σ = z² - 1, d H / d log σ = 1)."""
        self.g_log_std[...] = (g_log_prob[:, None] * (z**2 - 1.0)).sum(axis=0) + g_entropy.sum()
        return g_log_prob[:, None] * z / np.exp(self.log_std)


class ActorCritic:
    """SB3's default ``MlpPolicy``: a policy MLP (logits or Gaussian mean) and a separate value MLP.

    All parameters live in ``self.params`` (one float32 vector) and their gradients in ``self.grad``.
    """

    def __init__(self, obs_dim: int, action_space: spaces.Space, hidden_sizes, log_std_init: float, rng):
        gaussian = isinstance(action_space, spaces.Box)
        n_out = action_space.shape[0] if gaussian else int(action_space.n)
        pi_shapes = mlp_shapes([obs_dim, *hidden_sizes, n_out])
        vf_shapes = mlp_shapes([obs_dim, *hidden_sizes, 1])
        shapes = pi_shapes + vf_shapes + ([(n_out,)] if gaussian else [])
        self.params = np.zeros(sum(math.prod(s) for s in shapes), np.float32)
        self.grad = np.zeros_like(self.params)
        p, g = split_views(self.params, shapes), split_views(self.grad, shapes)
        n_pi, n_vf = len(pi_shapes), len(vf_shapes)
        self.pi = MLP(p[:n_pi], g[:n_pi])
        self.vf = MLP(p[n_pi : n_pi + n_vf], g[n_pi : n_pi + n_vf])
        # SB3 init: orthogonal weights, gain √2 in hidden layers, 0.01 on the policy output, 1 on the value output
        for net, out_gain in ((self.pi, 0.01), (self.vf, 1.0)):
            for k, W in enumerate(net.W):
                W[...] = orthogonal(*W.shape, out_gain if k == len(net.W) - 1 else math.sqrt(2), rng)
        if gaussian:
            p[-1][...] = log_std_init
            self.head = GaussianHead(p[-1], g[-1], action_space.low, action_space.high)
        else:
            self.head = CategoricalHead(n_out)

    def value(self, obs: np.ndarray) -> np.ndarray:
        return self.vf.forward(obs)[0][:, 0]


# ---------------------------------------------------------------------------------------------------------
# The PPO loss of one minibatch and its gradient


def clipped_surrogate(
    ratio: np.ndarray, advantages: np.ndarray, clip_range: float
) -> tuple[float, np.ndarray]:
    """-mean(min(r A, clip(r, 1-ε, 1+ε) A)) and its gradient in r.

    The min passes the slope A of r A, except where the clipped term is strictly smaller (there it is 0);
    inside [1-ε, 1+ε] the two terms are equal and both have slope A.
    """
    n = len(ratio)
    surrogate = advantages * ratio
    clipped = advantages * ratio.clip(1.0 - clip_range, 1.0 + clip_range)
    return -np.minimum(surrogate, clipped).sum() / n, (advantages * (surrogate <= clipped)) * (-1.0 / n)


def ppo_loss_and_grad(
    ac: ActorCritic,
    obs: np.ndarray,
    actions: np.ndarray,
    old_log_prob: np.ndarray,
    advantages: np.ndarray,
    returns: np.ndarray,
    cfg: PPOConfig,
) -> dict[str, float]:
    """SB3's PPO loss on one minibatch; writes its gradient into ``ac.grad`` and returns diagnostics.

    loss = -mean(min(r A, clip(r, 1-ε, 1+ε) A)) - ent_coef mean(H) + vf_coef mean((R - V)²),  r = π/π_old.
    """
    # forward
    pi_out, pi_hidden = ac.pi.forward(obs)
    v_out, vf_hidden = ac.vf.forward(obs)
    values = v_out[:, 0]
    log_prob, entropy, cache = ac.head.log_prob_entropy(pi_out, actions)
    n = len(advantages)  # (means are written sum / n: np.mean costs ~5 µs of Python per call here)
    if cfg.normalize_advantage and n > 1:
        centred = advantages - advantages.sum() / n
        advantages = centred / (math.sqrt(centred @ centred / (n - 1)) + 1e-8)  # torch's unbiased std
    log_ratio = log_prob - old_log_prob
    ratio = np.exp(log_ratio)
    policy_loss, g_ratio = clipped_surrogate(ratio, advantages, cfg.clip_range)
    value_error = values - returns
    value_loss = value_error @ value_error / n
    entropy_loss = -entropy.sum() / n
    # backward, by hand: d r / d log π = r, d H / d ... in the heads, d loss / d V = 2 vf_coef (V - R) / n
    g_log_prob = g_ratio * ratio
    g_entropy = np.full(n, -cfg.ent_coef / n, np.float32)
    ac.pi.backward(obs, pi_hidden, ac.head.backward(cache, g_log_prob, g_entropy))
    ac.vf.backward(obs, vf_hidden, (2.0 * cfg.vf_coef / n) * value_error[:, None])
    return {
        "loss": policy_loss + cfg.ent_coef * entropy_loss + cfg.vf_coef * value_loss,
        "policy_loss": policy_loss,
        "value_loss": value_loss,
        "entropy": -entropy_loss,
        "approx_kl": (ratio - 1.0 - log_ratio).sum() / n,
        "clip_fraction": np.count_nonzero(np.abs(ratio - 1.0) > cfg.clip_range) / n,
    }


# ---------------------------------------------------------------------------------------------------------
# Optimiser: gradient-norm clipping and Adam, exactly as torch does them


def clip_grad_norm(grad: np.ndarray, max_norm: float) -> float:
    """Scale ``grad`` in place to global 2-norm <= max_norm (``torch.nn.utils.clip_grad_norm_``); return the norm."""
    norm = float(np.sqrt(np.dot(grad, grad)))
    coef = max_norm / (norm + 1e-6)
    if coef < 1.0:
        grad *= coef
    return norm


class Adam:
    """``torch.optim.Adam`` (no weight decay, no amsgrad) on one flat parameter vector, updated in place."""

    def __init__(self, params: np.ndarray, lr: float, eps: float, betas: tuple[float, float] = (0.9, 0.999)):
        self.params, self.lr, self.eps, (self.beta1, self.beta2) = params, lr, eps, betas
        self.m, self.v, self.t = np.zeros_like(params), np.zeros_like(params), 0

    def step(self, grad: np.ndarray) -> None:
        self.t += 1
        self.m += (1.0 - self.beta1) * (grad - self.m)
        self.v *= self.beta2
        self.v += (1.0 - self.beta2) * grad * grad
        denom = np.sqrt(self.v) / math.sqrt(1.0 - self.beta2**self.t) + self.eps
        self.params -= (self.lr / (1.0 - self.beta1**self.t)) * self.m / denom


# ---------------------------------------------------------------------------------------------------------
# Environments: n copies stepped in a loop, reset in the same step they end


class SyncEnvs:
    """``n`` gymnasium envs stepped one after another with same-step autoreset.

    Env i is first reset with ``seed + i`` (as SB3's DummyVecEnv). Each finished episode's return, length, the
    total env steps and the wall-clock since ``t0`` are logged; the final observation of a truncated episode is
    returned so that its value can be bootstrapped.
    """

    def __init__(self, env_id: str, env_kwargs: tuple, n: int, seed: int):
        self.envs = [make_env(env_id, env_kwargs) for _ in range(n)]
        self.obs = np.stack([env.reset(seed=seed + i)[0] for i, env in enumerate(self.envs)]).astype(
            np.float32
        )
        self.ep_return, self.ep_length = np.zeros(n), np.zeros(n, np.int64)
        self.steps, self.t0 = 0, time.perf_counter()
        self.log: dict[str, list] = {"return": [], "length": [], "env_steps": [], "wall_s": []}

    def step(self, actions: np.ndarray, rewards: np.ndarray, terminated: np.ndarray, truncated: np.ndarray):
        """Step every env, writing into the (n,) arrays given; return [(env index, final obs of a truncation)]."""
        finals = []
        for i, env in enumerate(self.envs):
            obs, rewards[i], term, trunc, _ = env.step(actions[i])
            self.steps += 1
            self.ep_return[i] += rewards[i]
            self.ep_length[i] += 1
            terminated[i], truncated[i] = term, trunc and not term
            if term or trunc:
                if truncated[i]:
                    finals.append((i, np.asarray(obs, np.float32)))
                self.log["return"].append(float(self.ep_return[i]))
                self.log["length"].append(int(self.ep_length[i]))
                self.log["env_steps"].append(self.steps)
                self.log["wall_s"].append(time.perf_counter() - self.t0)
                self.ep_return[i], self.ep_length[i] = 0.0, 0
                obs, _ = env.reset()
            self.obs[i] = obs
        return finals

    def close(self) -> None:
        for env in self.envs:
            env.close()


# ---------------------------------------------------------------------------------------------------------
# Training


@dataclass
class Rollout:
    """Preallocated (T, n_envs, ...) buffers of one rollout, refilled in place every iteration."""

    obs: np.ndarray
    actions: np.ndarray
    """As sampled: unclipped for a Box (the env gets them clipped)."""
    rewards: np.ndarray
    terminated: np.ndarray
    truncated: np.ndarray
    """Episode ended by a time limit and not by failure."""
    values: np.ndarray
    """V(s_t)."""
    next_values: np.ndarray
    """V(s_{t+1}), or V(final observation) where the episode was truncated at t."""

    @classmethod
    def empty(cls, T: int, n: int, obs_dim: int, space: spaces.Space) -> Rollout:
        discrete = isinstance(space, spaces.Discrete)
        return cls(
            obs=np.zeros((T, n, obs_dim), np.float32),
            actions=np.zeros((T, n), np.int64) if discrete else np.zeros((T, n, *space.shape), np.float32),
            rewards=np.zeros((T, n), np.float32),
            terminated=np.zeros((T, n), bool),
            truncated=np.zeros((T, n), bool),
            values=np.zeros((T, n), np.float32),
            next_values=np.zeros((T, n), np.float32),
        )


def collect_rollout(ac: ActorCritic, envs: SyncEnvs, buf: Rollout, rng: np.random.Generator) -> None:
    """Fill ``buf`` with T steps of every env under the current policy.

    Per step only the policy net runs; the values V(s_t), V(s_{t+1}) and V(final observation) of truncated
    episodes are computed afterwards in one batch, which is exact because the policy does not change meanwhile.
    """
    T, n = buf.rewards.shape
    finals = []
    noise = ac.head.noise(rng, (T, n))
    for t in range(T):
        buf.obs[t] = envs.obs
        buf.actions[t] = ac.head.sample(ac.pi.forward(envs.obs)[0], noise[t])
        final = envs.step(ac.head.to_env(buf.actions[t]), buf.rewards[t], buf.terminated[t], buf.truncated[t])
        finals += [(t, i, obs) for i, obs in final]
    buf.values[...] = ac.value(buf.obs.reshape(T * n, -1)).reshape(T, n)
    buf.next_values[:-1] = buf.values[1:]
    buf.next_values[-1] = ac.value(envs.obs)
    if finals:
        t_idx, env_idx, final_obs = zip(*finals, strict=True)
        buf.next_values[t_idx, env_idx] = ac.value(np.stack(final_obs))


def ppo_update(ac: ActorCritic, optimizer: Adam, batch: dict[str, np.ndarray], cfg: PPOConfig, rng) -> dict:
    """``n_epochs`` shuffled passes of minibatch updates over one flattened rollout; mean diagnostics.

    ``rng.permutation`` draws one shuffle per epoch, as SB3's RolloutBuffer.get does.
    """
    size = len(batch["obs"])
    stats = []
    for _ in range(cfg.n_epochs):
        order = rng.permutation(size)
        for start in range(0, size, cfg.batch_size):
            idx = order[start : start + cfg.batch_size]
            stats.append(
                ppo_loss_and_grad(
                    ac, *(batch[k][idx] for k in ("obs", "actions", "log_prob", "advantages", "returns")), cfg
                )
            )
            clip_grad_norm(ac.grad, cfg.max_grad_norm)
            optimizer.step(ac.grad)
    return {key: float(np.mean([s[key] for s in stats])) for key in stats[0]}


def train(cfg: PPOConfig, seed: int, progress: bool = False) -> RunResult:
    """Train pglab's PPO for ``cfg.total_timesteps`` env steps with ``seed``, then test it deterministically."""
    rng = seed_everything(seed)
    envs = SyncEnvs(cfg.env_id, cfg.env_kwargs, cfg.n_envs, seed)
    space = envs.envs[0].action_space
    obs_dim = envs.obs.shape[1]
    ac = ActorCritic(obs_dim, space, cfg.hidden_sizes, cfg.log_std_init, rng)
    optimizer = Adam(ac.params, cfg.learning_rate, cfg.adam_eps)
    T, n = cfg.n_steps, cfg.n_envs
    buf = Rollout.empty(T, n, obs_dim, space)
    n_iterations = -(-cfg.total_timesteps // (T * n))
    updates = []
    iterations = range(n_iterations)
    if progress:
        from tqdm.auto import tqdm

        iterations = tqdm(iterations, desc=f"PPO seed {seed}", unit="rollout")
    start = envs.t0 = time.perf_counter()
    for iteration in iterations:
        # ROLLOUT: T steps of every env with the current policy, then the values
        collect_rollout(ac, envs, buf, rng)

        # ADVANTAGES: GAE(λ), bootstrapping time limits
        advantages, returns = compute_gae(
            buf.rewards,
            buf.values,
            buf.next_values,
            buf.terminated,
            buf.terminated | buf.truncated,
            cfg.gamma,
            cfg.gae_lambda,
        )
        # flatten env-major, as SB3's RolloutBuffer does, then the old log-probs in one pass
        batch = {"obs": buf.obs, "actions": buf.actions, "advantages": advantages, "returns": returns}
        batch = {k: np.swapaxes(v, 0, 1).reshape(T * n, *v.shape[2:]) for k, v in batch.items()}
        batch["log_prob"] = ac.head.log_prob_entropy(ac.pi.forward(batch["obs"])[0], batch["actions"])[0]

        # OPTIMISE: n_epochs of shuffled minibatch updates
        stats = ppo_update(ac, optimizer, batch, cfg, rng)
        if not np.isfinite(ac.params).all():
            raise FloatingPointError(
                f"PPO seed {seed}: parameters became non-finite in update {iteration} "
                f"(env step {envs.steps}); losses {stats}"
            )
        explained = (
            1 - np.var(returns - buf.values) / np.var(returns) if np.var(returns) > 0 else float("nan")
        )
        updates.append(
            {"update": iteration, "env_steps": envs.steps, **stats, "explained_variance": explained}
        )
    train_wall_s = time.perf_counter() - start
    envs.close()

    def greedy_env_action(obs: np.ndarray) -> np.ndarray:
        """The deterministic policy (argmax, or the mean clipped to the Box) as the env takes it."""
        return ac.head.to_env(ac.head.mode(ac.pi.forward(np.asarray(obs, np.float32)[None])[0]))[0]

    scalars, test_table = run_tests(greedy_env_action, cfg.env_id, cfg.env_kwargs, seed, cfg.test_episodes)
    log = envs.log
    return RunResult(
        episodes=episodes_frame(log["return"], log["length"], log["wall_s"], env_steps=log["env_steps"]),
        tables={"test": test_table, "updates": pd.DataFrame(updates)},
        scalars={
            **scalars,
            "train_wall_s": train_wall_s,
            "env_steps": float(envs.steps),
            "s_per_env_step": train_wall_s / envs.steps,
        },
    )
