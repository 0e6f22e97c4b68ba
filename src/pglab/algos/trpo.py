"""TRPO (Schulman et al. 2015; seed 003, slides 37-39) and Q-Prop (Gu et al. 2017; slides 42-48), top to bottom.

TRPO maximises the importance-weighted surrogate under a trust region on the policy:

    max_theta L(theta) = E_old[ pi_theta(a|s) / pi_old(a|s) A(s, a) ]   s.t.   KL-bar(theta) = E_s KL(pi_old || pi_theta) <= delta

Linearising L (gradient g) and expanding the KL to second order (its Hessian at theta_old is the Fisher matrix F)
gives the natural-gradient direction x = F^{-1} g, found by conjugate gradient from Fisher-vector products
F v = grad_theta (grad_theta KL-bar . v) (double backprop, never forming F), scaled to the trust-region boundary
beta = sqrt(2 delta / x^T F x), then shrunk by a backtracking line search until the exact KL is <= delta and the
surrogate improves (else the update is rejected). Advantages are GAE(lambda) from a learned V(s).
Defaults and update details are sb3-contrib's ``TRPO`` (Gaussian MLP policy with state-independent log-std,
separate value MLP fitted by Adam minibatches after the policy step), except the KL direction: here
KL(pi_old || pi_theta) as on slide 38 (sb3-contrib uses KL(pi_theta || pi_old); both have Hessian F at theta_old).

Q-Prop adds an off-policy critic Q_w(s, a) (a DDPG critic on all past transitions, targets with a' = mu_theta(s'))
and uses its first-order Taylor expansion around the policy mean as a control variate:

    A-bar(s, a) = grad_a Q_w(s, a)|a=mu(s) . (a - mu_theta(s))
    g = E_pi[ grad log pi(a|s) (A-hat - eta A-bar) ] + E_s[ eta grad_a Q_w(s, a)|a=mu(s) . grad_theta mu_theta(s) ]

The second (analytic, DPG-like) term restores what the first subtracts, because E_pi[grad log pi A-bar] equals it
for a Gaussian policy. eta per sample as in the authors' rllab++ code: ``one`` (eta = 1), ``conservative``
(eta = 1[A-hat A-bar > 0]), ``aggressive`` (eta = sign(A-hat A-bar)); ``zero`` keeps the critic but drops the
control variate, which is exactly TRPO. A per-sample eta depends on the action, so the adaptive options are
biased (the paper's unbiasedness argument assumes an eta(s) of the state only); :func:`bandit_gradient_samples`
measures it. The control variate is used once the critic has started training. The Q-Prop surrogate, whose
gradient at theta_old is g, replaces L in the same CG + line-search step. Advantage normalisation divides both
terms by the same std (rllab++ divides only the first, which changes their relative weight); the step direction
does not depend on that common scale.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
import pandas as pd
import torch
import torch.nn.functional as F
from torch import nn
from torch.nn.utils import parameters_to_vector, vector_to_parameters

from pglab.algos.common.env import check_env_spaces, make_env
from pglab.algos.common.evaluation import eval_frame, eval_row, evaluate, summarize_evals
from pglab.algos.common.gae import compute_gae
from pglab.algos.common.replay import ReplayBuffer
from pglab.algos.common.torch_nets import QNetwork, adam, hard_copy, obs_tensor, polyak_update
from pglab.results import RunResult, episodes_frame
from pglab.seeding import seed_everything
from pglab.validation import check_choice, check_env_kwargs, check_int, check_real, check_widths

ETAS = ("zero", "one", "conservative", "aggressive")

# ---------------------------------------------------------------------------------------------------------
# Configs


@dataclass(frozen=True)
class TRPOConfig:
    """pglab's TRPO. Defaults: sb3-contrib ``TRPO`` defaults with rl-baselines3-zoo's Pendulum-v1 overrides
    (reference continuous_control.md §1.7, §2.1); the zoo's gSDE exploration is not implemented."""

    env_id: str = "Pendulum-v1"
    """Gymnasium id (1-D Box observations, bounded 1-D Box actions)."""
    env_kwargs: tuple = ()
    """Keyword arguments for ``gym.make`` as (name, value) pairs."""
    total_timesteps: int = 100_000
    """Training budget in env steps, rounded up to whole batches (zoo Pendulum-v1: 1e5)."""
    n_steps: int = 2048
    """Env steps per policy update (zoo Pendulum-v1: 2 envs x 1024; sb3-contrib default 2048)."""
    gamma: float = 0.9
    """Discount factor (zoo Pendulum-v1: 0.9)."""
    gae_lambda: float = 0.95
    """GAE lambda (sb3-contrib default)."""
    target_kl: float = 0.01
    """Trust-region radius delta on the mean KL (sb3-contrib default)."""
    cg_max_steps: int = 15
    """Conjugate-gradient iterations (sb3-contrib default)."""
    cg_damping: float = 0.1
    """Damping c of the Fisher-vector product (F + c I) v (sb3-contrib default)."""
    line_search_shrinking_factor: float = 0.8
    """Backtracking factor of the line search (sb3-contrib default)."""
    line_search_max_iter: int = 10
    """Line-search trials before the step is rejected (sb3-contrib default)."""
    n_critic_updates: int = 15
    """Epochs of value-function minibatch updates per batch (zoo Pendulum-v1: 15)."""
    learning_rate: float = 1e-3
    """Adam step size of the value function (sb3-contrib default)."""
    batch_size: int = 128
    """Minibatch size of the value-function updates (sb3-contrib default)."""
    hidden_sizes: tuple = (64, 64)
    """Hidden widths of the policy mean and of the value MLP, tanh (SB3 MlpPolicy default)."""
    log_std_init: float = 0.0
    """Initial log-std of the Gaussian policy (SB3 default)."""
    normalize_advantage: bool = True
    """Standardise the advantages of each batch (sb3-contrib default)."""
    eval_every: int = 4_096
    """Evaluate after the first update at or past each multiple of this many env steps (pglab protocol)."""
    eval_episodes: int = 10
    """Deterministic (mean-action) episodes per evaluation, seeds ``eval_seed(seed, k)`` (pglab protocol)."""

    def __post_init__(self) -> None:
        owner = type(self).__name__
        check_env_kwargs(owner, self.env_kwargs)
        for name, low in [
            ("total_timesteps", 1),
            ("n_steps", 2),
            ("cg_max_steps", 1),
            ("line_search_max_iter", 1),
            ("n_critic_updates", 0),
            ("batch_size", 1),
            ("eval_every", 1),
            ("eval_episodes", 1),
        ]:
            check_int(owner, name, getattr(self, name), low)
        check_real(owner, "gamma", self.gamma, 0.0, 1.0)
        check_real(owner, "gae_lambda", self.gae_lambda, 0.0, 1.0)
        check_real(owner, "target_kl", self.target_kl, 0.0, low_open=True)
        check_real(owner, "cg_damping", self.cg_damping, 0.0)
        check_real(
            owner,
            "line_search_shrinking_factor",
            self.line_search_shrinking_factor,
            0.0,
            1.0,
            low_open=True,
            high_open=True,
        )
        check_real(owner, "learning_rate", self.learning_rate, 0.0, low_open=True)
        check_real(owner, "log_std_init", self.log_std_init)
        check_widths(owner, "hidden_sizes", self.hidden_sizes)
        if not isinstance(self.normalize_advantage, bool):
            raise TypeError(f"{owner}.normalize_advantage must be a bool, got {self.normalize_advantage!r}")
        check_env_spaces(owner, self.env_id, self.env_kwargs, discrete_actions=False, unbounded_actions=False)

    label: ClassVar[str] = "TRPO"

    def run(self, seed: int, progress: bool = False) -> RunResult:
        """Train one run from scratch with ``seed``; see :func:`train`."""
        return train(self, seed, progress)


@dataclass(frozen=True)
class QPropConfig(TRPOConfig):
    """Q-Prop on pglab's TRPO. Critic defaults: the authors' rllab++ ``BatchPolopt`` defaults unless stated."""

    eta: str = "conservative"
    """Control-variate weight: ``zero`` (= TRPO), ``one``, ``conservative`` or ``aggressive`` (Q-Prop paper;
    conservative is its headline variant)."""
    critic_hidden_sizes: tuple = (100, 100)
    """Hidden widths of the ReLU critic Q_w(s, a) on [s, a] (pglab's choice)."""
    critic_learning_rate: float = 1e-3
    """Adam step size of the critic (rllab++ ``qf_learning_rate``)."""
    critic_batch_size: int = 32
    """Critic minibatch size (rllab++ ``qf_batch_size``)."""
    critic_tau: float = 0.001
    """Polyak coefficient of the critic's target network (rllab++ ``soft_target_tau``)."""
    critic_updates_ratio: float = 1.0
    """Critic gradient steps per collected env step (rllab++ ``qf_updates_ratio``)."""
    critic_learning_starts: int = 10_000
    """Transitions in the replay buffer before the critic trains and the control variate is used
    (rllab++ ``min_pool_size``)."""
    replay_size: int = 1_000_000
    """Replay buffer capacity (rllab++ ``replay_pool_size``)."""

    label: ClassVar[str] = "Q-Prop"

    def __post_init__(self) -> None:
        super().__post_init__()
        owner = type(self).__name__
        check_choice(owner, "eta", self.eta, ETAS)
        check_widths(owner, "critic_hidden_sizes", self.critic_hidden_sizes)
        check_real(owner, "critic_learning_rate", self.critic_learning_rate, 0.0, low_open=True)
        check_int(owner, "critic_batch_size", self.critic_batch_size, 1)
        check_real(owner, "critic_tau", self.critic_tau, 0.0, 1.0, low_open=True)
        check_real(owner, "critic_updates_ratio", self.critic_updates_ratio, 0.0)
        check_int(owner, "critic_learning_starts", self.critic_learning_starts, 1)
        check_int(owner, "replay_size", self.replay_size, 1)


# ---------------------------------------------------------------------------------------------------------
# Networks: SB3's MlpPolicy for continuous actions (tanh MLPs, orthogonal init, state-independent log-std)


def tanh_mlp(sizes: tuple[int, ...], output_gain: float) -> nn.Sequential:
    """tanh MLP with orthogonal weights (gain sqrt(2) hidden, ``output_gain`` last) and zero biases (SB3)."""
    layers: list[nn.Module] = []
    for k, (n_in, n_out) in enumerate(zip(sizes[:-1], sizes[1:], strict=True)):
        last = k == len(sizes) - 2
        linear = nn.Linear(n_in, n_out)
        nn.init.orthogonal_(linear.weight, gain=output_gain if last else math.sqrt(2))
        nn.init.zeros_(linear.bias)
        layers += [linear] if last else [linear, nn.Tanh()]
    return nn.Sequential(*layers)


class GaussianPolicy(nn.Module):
    """pi_theta(a|s) = N(mu_theta(s), diag(exp(log_std))^2), log_std a free parameter vector."""

    def __init__(
        self, obs_dim: int, act_dim: int, hidden_sizes: tuple[int, ...], log_std_init: float = 0.0
    ) -> None:
        super().__init__()
        self.mean = tanh_mlp((obs_dim, *hidden_sizes, act_dim), output_gain=0.01)
        self.log_std = nn.Parameter(torch.full((act_dim,), float(log_std_init)))

    def distribution(self, obs: torch.Tensor) -> torch.distributions.Normal:
        return torch.distributions.Normal(self.mean(obs), self.log_std.exp().expand(obs.shape[0], -1))

    def log_prob(self, obs: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        """log pi(a|s) summed over action dimensions, (B,)."""
        return self.distribution(obs).log_prob(actions).sum(-1)


def mean_kl(old: torch.distributions.Normal, new: torch.distributions.Normal) -> torch.Tensor:
    """KL-bar = mean over states of KL(old || new), summed over action dimensions."""
    return torch.distributions.kl_divergence(old, new).sum(-1).mean()


# ---------------------------------------------------------------------------------------------------------
# The TRPO step: gradient, Fisher-vector products, conjugate gradient, line search


def flat_grad(y: torch.Tensor, params: list[torch.Tensor], **kwargs) -> torch.Tensor:
    """d y / d params as one flat vector."""
    return torch.cat([g.reshape(-1) for g in torch.autograd.grad(y, params, **kwargs)])


def fisher_vector_product(kl: torch.Tensor, params: list[torch.Tensor], damping: float) -> Callable:
    """v -> (F + damping I) v with F the Hessian of ``kl`` (a function of params with minimum 0 at the current
    params, so its Hessian there is the Fisher matrix) by double backprop: F v = grad (grad kl . v)."""
    grad_kl = flat_grad(kl, params, create_graph=True)

    def product(v: torch.Tensor) -> torch.Tensor:
        return flat_grad(grad_kl @ v, params, retain_graph=True) + damping * v

    return product


def conjugate_gradient(
    matvec: Callable, b: torch.Tensor, max_iter: int, residual_tol: float = 1e-10
) -> torch.Tensor:
    """Approximate solution x of A x = b for symmetric positive-definite A given only v -> A v (from x = 0)."""
    x = torch.zeros_like(b)
    r, p = b.clone(), b.clone()
    rr = r @ r
    for _ in range(max_iter):
        if rr < residual_tol:
            break
        Ap = matvec(p)
        alpha = rr / (p @ Ap)
        x += alpha * p
        r -= alpha * Ap
        rr_new = r @ r
        p = r + (rr_new / rr) * p
        rr = rr_new
    return x


def trust_region_step(
    policy: GaussianPolicy,
    surrogate: Callable[[], torch.Tensor],
    kl: Callable[[], torch.Tensor],
    cfg: TRPOConfig,
) -> dict[str, float]:
    """One TRPO update of ``policy`` in place: natural gradient by CG, scaled to the KL boundary, backtracking.

    ``surrogate()`` and ``kl()`` evaluate the objective and KL-bar(theta) at the policy's current parameters.
    A trial is accepted if KL-bar <= target_kl and the surrogate increased; if none is, the old parameters stay.
    ``cg_residual`` is |(F + cI) x - g| / |g| of the CG solution x (how well the natural gradient was solved).
    """
    params = [p for p in policy.parameters()]
    old_params = parameters_to_vector(params).detach()
    objective = surrogate()
    g = flat_grad(objective, params)
    fvp = fisher_vector_product(kl(), params, cfg.cg_damping)
    direction = conjugate_gradient(fvp, g, cfg.cg_max_steps)
    f_direction = fvp(direction)
    shs = direction @ f_direction
    cg_residual = (torch.linalg.vector_norm(f_direction - g) / torch.linalg.vector_norm(g)).item()
    full_step = torch.sqrt(2.0 * cfg.target_kl / shs) * direction
    old_objective = objective.item()
    # a non-finite step (e.g. a zero gradient gives x^T F x = 0) is not tried at all
    max_trials = cfg.line_search_max_iter if torch.isfinite(full_step).all() else 0
    coefficient, accepted, trials = 1.0, False, 0
    with torch.no_grad():
        while not accepted and trials < max_trials:
            trials += 1
            vector_to_parameters(old_params + coefficient * full_step, params)
            new_objective, new_kl = surrogate().item(), kl().item()
            accepted = new_kl <= cfg.target_kl and new_objective > old_objective
            if not accepted:
                coefficient *= cfg.line_search_shrinking_factor
        if not accepted:
            vector_to_parameters(old_params, params)
            new_objective, new_kl, coefficient = old_objective, 0.0, 0.0
    return {
        "surrogate_gain": new_objective - old_objective,
        "kl": new_kl,
        "step_fraction": coefficient,
        "line_search_trials": trials,
        "cg_residual": cg_residual,
        "accepted": float(accepted),
    }


# ---------------------------------------------------------------------------------------------------------
# Q-Prop: the control variate and its surrogate


def taylor_control_variate(
    critic: nn.Module, obs: torch.Tensor, actions: torch.Tensor, mean: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor]:
    """A-bar(s, a) = grad_a Q_w(s, mu) . (a - mu) (B,) and the action gradient grad_a Q_w(s, mu) (B, d)."""
    mu = mean.detach().requires_grad_(True)
    (dq,) = torch.autograd.grad(critic(obs, mu).sum(), mu)
    return ((actions - mu.detach()) * dq).sum(-1), dq


def qprop_eta(advantages: torch.Tensor, a_bar: torch.Tensor, option: str) -> torch.Tensor:
    """Per-sample eta of the authors' rllab++ code ('ones', 'adapt1' = conservative, 'adapt2' = aggressive)."""
    if option == "zero":
        return torch.zeros_like(advantages)
    if option == "one":
        return torch.ones_like(advantages)
    if option == "conservative":
        return (advantages * a_bar > 0).to(advantages.dtype)
    if option == "aggressive":
        return torch.sign(advantages * a_bar)
    raise ValueError(f"eta must be one of {ETAS}, got {option!r}")


def normalise(x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """(x - mean) / (std + 1e-8) and the scale 1 / (std + 1e-8) (sb3-contrib's normalisation, unbiased std)."""
    scale = 1.0 / (x.std() + 1e-8)
    return (x - x.mean()) * scale, scale


def policy_surrogates(
    policy: GaussianPolicy,
    obs: torch.Tensor,
    actions: torch.Tensor,
    advantages: torch.Tensor,
    normalize: bool,
    critic: nn.Module | None = None,
    eta_option: str = "zero",
) -> tuple[Callable[[], torch.Tensor], Callable[[], torch.Tensor], dict[str, float]]:
    """The surrogate and KL-bar closures of one TRPO (``critic=None``) or Q-Prop update, plus diagnostics.

    TRPO: L(theta) = mean(ratio A), A the (normalised) GAE advantages.
    Q-Prop: L(theta) = mean(ratio (A - eta A-bar)') + mean(eta (Q_w(s, mu_theta(s)) - Q_w(s, mu_old(s)))) * scale,
    where ' is the normalisation of A - eta A-bar and scale its 1/std; at theta_old its gradient is the Q-Prop g.
    """
    with torch.no_grad():
        old = policy.distribution(obs)
        old_log_prob = old.log_prob(actions).sum(-1)
    info: dict[str, float] = {}
    scale = torch.tensor(1.0)
    if critic is not None:
        a_bar, _ = taylor_control_variate(critic, obs, actions, old.loc)
        eta = qprop_eta(advantages, a_bar, eta_option)
        residual = advantages - eta * a_bar
        info = {
            "eta_mean": eta.mean().item(),
            "cv_corr": float(torch.corrcoef(torch.stack([advantages, a_bar]))[0, 1]),
            "var_ratio": (residual.var() / advantages.var()).item(),
        }
        advantages = residual
        with torch.no_grad():
            q_old = critic(obs, old.loc)[:, 0]
    if normalize:
        advantages, scale = normalise(advantages)

    def surrogate() -> torch.Tensor:
        ratio = torch.exp(policy.log_prob(obs, actions) - old_log_prob)
        value = (ratio * advantages).mean()
        if critic is not None:
            value = value + (eta * (critic(obs, policy.mean(obs))[:, 0] - q_old)).mean() * scale
        return value

    def kl() -> torch.Tensor:
        return mean_kl(old, policy.distribution(obs))

    return surrogate, kl, info


class QPropCritic:
    """Q_w(s, a) trained DDPG-style on every transition so far: y = r + gamma (1 - terminated) Q_w-(s', mu_theta(s'))
    (rllab++ ``qprop_use_mean_action``), Adam, Polyak-averaged target; replay indices from its own Generator."""

    def __init__(self, cfg: QPropConfig, obs_dim: int, act_dim: int, seed: int) -> None:
        self.cfg = cfg
        self.q = QNetwork(obs_dim, act_dim, cfg.critic_hidden_sizes)
        self.q_target = hard_copy(self.q)
        self.opt = adam(self.q.parameters(), cfg.critic_learning_rate)
        self.buffer = ReplayBuffer(cfg.replay_size, obs_dim, act_dim)
        self.rng = np.random.default_rng(
            [seed, 1]
        )  # a stream apart from the policy's, so eta=zero equals TRPO
        self.trained = False

    def fit(self, policy: GaussianPolicy, n_new: int, gamma: float) -> float:
        """``ceil(ratio * n_new)`` gradient steps once the buffer holds ``critic_learning_starts`` transitions;
        returns the mean TD loss (nan if it did not train)."""
        cfg = self.cfg
        if self.buffer.size < cfg.critic_learning_starts:
            return float("nan")
        losses = []
        for _ in range(math.ceil(cfg.critic_updates_ratio * n_new)):
            batch = self.buffer.sample(cfg.critic_batch_size, self.rng)
            with torch.no_grad():
                next_q = self.q_target(batch.next_obs, policy.mean(batch.next_obs))
                target = batch.reward + (1.0 - batch.terminated) * gamma * next_q
            loss = F.mse_loss(self.q(batch.obs, batch.action), target)
            self.opt.zero_grad()
            loss.backward()
            self.opt.step()
            polyak_update(self.q.parameters(), self.q_target.parameters(), cfg.critic_tau)
            losses.append(loss.item())
        self.trained = self.trained or bool(losses)
        return float(np.mean(losses)) if losses else float("nan")


# ---------------------------------------------------------------------------------------------------------
# Training loop


def value_update(vf: nn.Module, opt: torch.optim.Optimizer, obs, returns, cfg: TRPOConfig, rng) -> float:
    """``n_critic_updates`` shuffled epochs of MSE minibatch steps of V(s) towards the lambda-returns."""
    losses = []
    for _ in range(cfg.n_critic_updates):
        order = torch.from_numpy(rng.permutation(len(obs)))
        for start in range(0, len(obs), cfg.batch_size):
            idx = order[start : start + cfg.batch_size]
            loss = F.mse_loss(vf(obs[idx])[:, 0], returns[idx])
            opt.zero_grad()
            loss.backward()
            opt.step()
            losses.append(loss.item())
    return float(np.mean(losses)) if losses else float("nan")


class EpisodeLog:
    """The training env's current episode and the log of finished ones (return, length, wall-clock)."""

    def __init__(self, env, seed: int, start: float) -> None:
        self.env, self.start = env, start
        self.obs, _ = env.reset(seed=seed)
        self.episode_return, self.episode_length = 0.0, 0
        self.log: dict[str, list] = {"return": [], "length": [], "wall_s": []}

    def step(self, action: np.ndarray) -> tuple:
        """Step the env with ``action``; on an episode end log it and reset. Returns the step's transition."""
        obs = self.obs
        next_obs, reward, terminated, truncated, _ = self.env.step(action)
        self.episode_return, self.episode_length = (
            self.episode_return + float(reward),
            self.episode_length + 1,
        )
        if terminated or truncated:
            self.log["return"].append(self.episode_return)
            self.log["length"].append(self.episode_length)
            self.log["wall_s"].append(time.perf_counter() - self.start)
            self.obs, _ = self.env.reset()
            self.episode_return, self.episode_length = 0.0, 0
        else:
            self.obs = next_obs
        return obs, reward, next_obs, terminated, truncated


def rollout_buffer(T: int, obs_dim: int, act_dim: int) -> dict[str, np.ndarray]:
    """float32 arrays for one batch of ``T`` steps (``end`` marks an episode's last step)."""
    return {
        "obs": np.zeros((T, obs_dim), np.float32),
        "next_obs": np.zeros((T, obs_dim), np.float32),
        "actions": np.zeros((T, act_dim), np.float32),
        "rewards": np.zeros(T, np.float32),
        "terminated": np.zeros(T, np.float32),
        "end": np.zeros(T, np.float32),
    }


def collect_batch(policy: GaussianPolicy, episodes: EpisodeLog, buf: dict, rng, critic, low, high) -> None:
    """ROLLOUT: ``T`` steps of the Gaussian policy (noise from ``rng``), actions clipped only on the way to the
    env; every transition also goes to the Q-Prop critic's replay buffer."""
    std = policy.log_std.detach().exp().numpy()
    act_dim = buf["actions"].shape[1]
    for t in range(len(buf["rewards"])):
        with torch.no_grad():
            mean = policy.mean(obs_tensor(episodes.obs)).numpy()
        action = (mean + std * rng.standard_normal(act_dim)).astype(np.float32)
        obs, reward, next_obs, terminated, truncated = episodes.step(np.clip(action, low, high))
        buf["obs"][t], buf["actions"][t], buf["rewards"][t], buf["next_obs"][t] = (
            obs,
            action,
            reward,
            next_obs,
        )
        buf["terminated"][t], buf["end"][t] = terminated, terminated or truncated
        if critic is not None:
            critic.buffer.add(obs, action, reward, next_obs, terminated)


def update(policy, vf, vf_opt, critic, buf: dict, cfg: TRPOConfig, rng) -> dict[str, float]:
    """One batch's learning: GAE(lambda) advantages from V of the real next states, the Q-Prop critic's fit
    (before the policy step, rllab++ order), one trust-region step, then the value regression."""
    obs_t, next_obs_t = torch.from_numpy(buf["obs"]), torch.from_numpy(buf["next_obs"])
    with torch.no_grad():
        values, next_values = vf(obs_t)[:, 0].numpy(), vf(next_obs_t)[:, 0].numpy()
    advantages, returns = compute_gae(
        buf["rewards"], values, next_values, buf["terminated"], buf["end"], cfg.gamma, cfg.gae_lambda
    )
    stats: dict[str, float] = {}
    if critic is not None:
        stats["critic_loss"] = critic.fit(policy, len(buf["rewards"]), cfg.gamma)
    use_cv = critic is not None and critic.trained
    surrogate, kl, info = policy_surrogates(
        policy,
        obs_t,
        torch.from_numpy(buf["actions"]),
        torch.from_numpy(advantages),
        cfg.normalize_advantage,
        critic.q if use_cv else None,
        cfg.eta if use_cv else "zero",
    )
    stats.update(info)
    stats.update(trust_region_step(policy, surrogate, kl, cfg))
    stats["value_loss"] = value_update(vf, vf_opt, obs_t, torch.from_numpy(returns), cfg, rng)
    return stats


def train(cfg: TRPOConfig, seed: int, progress: bool = False) -> RunResult:
    """Train TRPO (or Q-Prop, for a :class:`QPropConfig`) for ``cfg.total_timesteps`` env steps with ``seed``.

    RNG streams: the numpy Generator of ``seed_everything(seed)`` draws the policy's action noise and the
    value-function shuffles; torch's global generator draws the initial weights (policy, value, then critic).
    """
    rng = seed_everything(seed)
    env, eval_env = make_env(cfg.env_id, cfg.env_kwargs), make_env(cfg.env_id, cfg.env_kwargs)
    obs_dim, act_dim = env.observation_space.shape[0], env.action_space.shape[0]
    low, high = env.action_space.low, env.action_space.high
    policy = GaussianPolicy(obs_dim, act_dim, cfg.hidden_sizes, cfg.log_std_init)
    vf = tanh_mlp((obs_dim, *cfg.hidden_sizes, 1), output_gain=1.0)
    vf_opt = torch.optim.Adam(vf.parameters(), lr=cfg.learning_rate, foreach=True)
    critic = QPropCritic(cfg, obs_dim, act_dim, seed) if isinstance(cfg, QPropConfig) else None

    def greedy_env_action(o: np.ndarray) -> np.ndarray:
        with torch.no_grad():
            return np.clip(policy.mean(obs_tensor(o)).numpy(), low, high)

    eval_rows: list[dict] = []
    updates: list[dict] = []
    start = time.perf_counter()

    def evaluate_now(t: int) -> None:
        returns, _ = evaluate(greedy_env_action, eval_env, seed, cfg.eval_episodes)
        eval_rows.append(eval_row(returns, t, time.perf_counter() - start))

    evaluate_now(0)
    T, env_steps = cfg.n_steps, 0
    buf = rollout_buffer(T, obs_dim, act_dim)
    episodes = EpisodeLog(env, seed, start)
    n_iterations = -(-cfg.total_timesteps // T)
    iterations = range(n_iterations)
    if progress:
        from tqdm.auto import tqdm

        iterations = tqdm(iterations, desc=f"{cfg.label} seed {seed}", unit="batch")
    for iteration in iterations:
        collect_batch(policy, episodes, buf, rng, critic, low, high)
        env_steps += T
        stats = update(policy, vf, vf_opt, critic, buf, cfg, rng)
        if not all(math.isfinite(p) for p in parameters_to_vector(policy.parameters()).tolist()):
            raise FloatingPointError(
                f"{cfg.label} seed {seed}: non-finite policy after update {iteration}: {stats}"
            )
        std = policy.log_std.detach().exp().mean().item()
        updates.append({"update": iteration, "env_steps": env_steps, **stats, "std": std})
        if env_steps // cfg.eval_every > (env_steps - T) // cfg.eval_every or iteration == n_iterations - 1:
            evaluate_now(env_steps)
    train_wall_s = time.perf_counter() - start
    env.close()
    eval_env.close()
    log = episodes.log
    return RunResult(
        episodes=episodes_frame(log["return"], log["length"], log["wall_s"]),
        tables={"eval": eval_frame(eval_rows), "updates": pd.DataFrame(updates)},
        scalars=summarize_evals(eval_rows, train_wall_s, env_steps),
    )


# ---------------------------------------------------------------------------------------------------------
# Exact check: the Q-Prop estimator on a one-step bandit whose Q is known (seed 003 slides 43-48)


class QuadraticBandit(nn.Module):
    """One-step task r(s, a) = -|a - m(s)|^2, m(s) = offset + tanh(s_{1..d}); it serves as its own exact critic.

    For a ~ N(mu, diag sigma^2): V(s) = -|mu - m(s)|^2 - sum sigma^2, so the exact advantage is r - V, and the
    expected return is differentiable in closed form. ``offset`` puts the optimum several sigma from the initial
    mean, where Q is close to linear over the policy's samples (the regime Q-Prop's Taylor expansion targets).
    """

    def __init__(self, act_dim: int, offset: float = 2.0) -> None:
        super().__init__()
        self.act_dim, self.offset = act_dim, offset

    def optimum(self, obs: torch.Tensor) -> torch.Tensor:
        return self.offset + torch.tanh(obs[:, : self.act_dim])

    def forward(self, obs: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        return -((action - self.optimum(obs)) ** 2).sum(-1, keepdim=True)

    def value(self, obs: torch.Tensor, dist: torch.distributions.Normal) -> torch.Tensor:
        return -((dist.loc - self.optimum(obs)) ** 2 + dist.scale**2).sum(-1)


def bandit_gradient_samples(
    policy: GaussianPolicy,
    bandit: QuadraticBandit,
    obs: torch.Tensor,
    n_batches: int,
    eta_options: tuple[str, ...],
    generator: torch.Generator,
) -> dict[str, np.ndarray]:
    """``n_batches`` gradient estimates (rows) per eta option: each batch draws one action per state of ``obs``
    from the policy, takes the exact advantage r - V(s), and differentiates :func:`policy_surrogates` (no
    normalisation) at theta_old; ``zero`` is the plain likelihood-ratio (TRPO) gradient. The same actions serve all
    options, so their differences are the control variate's doing."""
    params = list(policy.parameters())
    samples: dict[str, list[np.ndarray]] = {eta: [] for eta in eta_options}
    for _ in range(n_batches):
        with torch.no_grad():
            dist = policy.distribution(obs)
            noise = torch.randn(dist.loc.shape, generator=generator, dtype=dist.loc.dtype)
            actions = dist.loc + dist.scale * noise
            advantages = bandit(obs, actions)[:, 0] - bandit.value(obs, dist)
        for eta in eta_options:
            surrogate, _, _ = policy_surrogates(policy, obs, actions, advantages, False, bandit, eta)
            samples[eta].append(flat_grad(surrogate(), params).numpy())
    return {eta: np.stack(rows) for eta, rows in samples.items()}


def bandit_exact_gradient(policy: GaussianPolicy, bandit: QuadraticBandit, obs: torch.Tensor) -> np.ndarray:
    """d/dtheta of the expected reward mean_s V(s) in closed form (autograd through :meth:`QuadraticBandit.value`)."""
    return flat_grad(bandit.value(obs, policy.distribution(obs)).mean(), list(policy.parameters())).numpy()
