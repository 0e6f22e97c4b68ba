"""Policies.

Linear numpy policies (top of this file): a softmax with action-specific weights on state features and a
Gaussian with linear mean and log-standard-deviation. They are batched over any leading axes (e.g. runs),
so one object serves the exact finite-MDP tools (:mod:`pglab.mdp`) and the vectorised online learners
(:mod:`pglab.algos.offpolicy.tabular`). Parameters are arrays of shape ``(..., *policy.param_shape)``.
"""

from __future__ import annotations

import numpy as np

from pglab.validation import check_int

# --------------------------------------------------------------------------------------------------
# Linear numpy policies
# --------------------------------------------------------------------------------------------------


class LinearSoftmaxPolicy:
    """pi(a|s) proportional to exp(theta_a . phi(s)); theta has shape (..., n_actions, n_features).

    Score for parameter block a': (1[a' = a] - pi(a'|s)) phi(s) (Sutton & Barto 2nd ed. §13.3).
    """

    discrete = True

    def __init__(self, n_actions: int, n_features: int) -> None:
        self.n_actions = check_int(type(self).__name__, "n_actions", n_actions, 1)
        self.n_features = check_int(type(self).__name__, "n_features", n_features, 1)
        self.param_shape = (self.n_actions, self.n_features)
        self._actions = np.arange(self.n_actions)

    def probs(self, theta: np.ndarray, phi: np.ndarray) -> np.ndarray:
        """Action probabilities (..., n_actions) at features phi (..., n_features)."""
        logits = np.add.reduce(theta * phi[..., None, :], axis=-1)
        logits -= np.maximum.reduce(logits, axis=-1)[..., None]
        weights = np.exp(logits)
        weights /= np.add.reduce(weights, axis=-1)[..., None]
        return weights

    def score_from_probs(self, probs: np.ndarray, phi: np.ndarray, action: np.ndarray) -> np.ndarray:
        """grad_theta ln pi(action|s), shape (..., n_actions, n_features), from precomputed probabilities."""
        indicator = self._actions == np.asarray(action)[..., None]
        return (indicator - probs)[..., None] * phi[..., None, :]

    def prob_and_score(
        self, theta: np.ndarray, phi: np.ndarray, action: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """(pi(action|s), grad_theta ln pi(action|s)) for a batch of states and integer actions."""
        probs = self.probs(theta, phi)
        indicator = self._actions == np.asarray(action)[..., None]
        prob = np.add.reduce(probs * indicator, axis=-1)
        return prob, (indicator - probs)[..., None] * phi[..., None, :]

    def sample(self, theta: np.ndarray, phi: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """One action per leading index, drawn from pi."""
        cumulative = np.cumsum(self.probs(theta, phi), axis=-1)
        u = rng.random(cumulative.shape[:-1])
        return np.minimum((u[..., None] >= cumulative).sum(axis=-1), self.n_actions - 1)

    def table(self, theta: np.ndarray, features: np.ndarray) -> np.ndarray:
        """pi[s, a] for one parameter array theta (n_actions, n_features) and features[s, k]."""
        return self.probs(np.asarray(theta, dtype=np.float64)[None], np.asarray(features, dtype=np.float64))

    def score_table(self, theta: np.ndarray, features: np.ndarray) -> np.ndarray:
        """score[s, a, j] with the parameters flattened (j = a' * n_features + k), for :mod:`pglab.mdp`."""
        features = np.asarray(features, dtype=np.float64)
        probs = self.table(theta, features)
        n_states = features.shape[0]
        actions = np.broadcast_to(np.arange(self.n_actions), (n_states, self.n_actions))
        score = self.score_from_probs(probs[:, None, :], features[:, None, :], actions)
        return score.reshape(n_states, self.n_actions, -1)


class LinearGaussianPolicy:
    """a ~ N(mu, sigma^2) with mu = theta_mu . phi(s) and sigma = exp(theta_sigma . phi(s)).

    theta has shape (..., 2, n_features): row 0 is theta_mu, row 1 theta_sigma. Scores
    (Sutton & Barto 2nd ed. §13.7): d/d theta_mu = (a - mu) / sigma^2 phi, d/d theta_sigma = ((a - mu)^2 / sigma^2 - 1) phi.
    """

    discrete = False

    def __init__(self, n_features: int) -> None:
        self.n_features = check_int(type(self).__name__, "n_features", n_features, 1)
        self.param_shape = (2, self.n_features)

    def mean_std(self, theta: np.ndarray, phi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(mu, sigma), each of shape (...,)."""
        linear = np.sum(theta * phi[..., None, :], axis=-1)
        return linear[..., 0], np.exp(linear[..., 1])

    def log_density(self, theta: np.ndarray, phi: np.ndarray, action: np.ndarray) -> np.ndarray:
        """ln N(action; mu, sigma^2)."""
        mu, sigma = self.mean_std(theta, phi)
        z = (np.asarray(action) - mu) / sigma
        return -0.5 * z**2 - np.log(sigma) - 0.5 * np.log(2 * np.pi)

    def prob_and_score(
        self, theta: np.ndarray, phi: np.ndarray, action: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """(density at action, grad_theta ln density), the density unclipped."""
        mu, sigma = self.mean_std(theta, phi)
        z = (np.asarray(action) - mu) / sigma
        density = np.exp(-0.5 * z**2) / (sigma * np.sqrt(2 * np.pi))
        coefficients = np.stack([z / sigma, z**2 - 1.0], axis=-1)
        return density, coefficients[..., None] * phi[..., None, :]

    def sample(self, theta: np.ndarray, phi: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """One action per leading index, drawn from N(mu, sigma^2)."""
        mu, sigma = self.mean_std(theta, phi)
        return mu + sigma * rng.standard_normal(mu.shape)


# --------------------------------------------------------------------------------------------------
# Torch MLP policies and value functions (REINFORCE, one-step actor-critic)
# --------------------------------------------------------------------------------------------------
# Weights are drawn from a numpy Generator (not torch's global RNG), so that the batched numpy engine
# (pglab.algos.reinforce.batched) can draw exactly the same initial parameters for every run.

import torch  # noqa: E402  (torch is needed only by this section)
from torch import nn  # noqa: E402

#: ``normal``: weights N(0, 1), zero biases (the lab's starter policy, seed 001/002);
#: ``uniform``: weights and biases U(-1/sqrt(fan_in), 1/sqrt(fan_in)), the distribution of torch.nn.Linear's default.
INIT_SCHEMES = ("normal", "uniform")


def mlp_init_arrays(
    sizes: tuple[int, ...], scheme: str, rng: np.random.Generator
) -> list[tuple[np.ndarray, np.ndarray]]:
    """Initial ``(weight (out, in), bias (out,))`` of each layer of an MLP with layer widths ``sizes``.

    Draw order (part of the documented RNG streams): layer by layer, weight (row-major ``(out, in)``) then bias.
    """
    if scheme not in INIT_SCHEMES:
        raise ValueError(f"init scheme must be one of {INIT_SCHEMES}, got {scheme!r}")
    layers = []
    for fan_in, fan_out in zip(sizes[:-1], sizes[1:], strict=True):
        if scheme == "normal":
            weight, bias = rng.standard_normal((fan_out, fan_in)), np.zeros(fan_out)
        else:
            bound = 1.0 / np.sqrt(fan_in)
            weight = rng.uniform(-bound, bound, size=(fan_out, fan_in))
            bias = rng.uniform(-bound, bound, size=fan_out)
        layers.append((weight, bias))
    return layers


class MLP(nn.Module):
    """Float64 MLP ``sizes[0] -> ... -> sizes[-1]`` with ReLU between layers, initialised from a numpy Generator."""

    def __init__(self, sizes: tuple[int, ...], scheme: str, rng: np.random.Generator) -> None:
        super().__init__()
        layers: list[nn.Module] = []
        for k, (weight, bias) in enumerate(mlp_init_arrays(sizes, scheme, rng)):
            linear = nn.Linear(weight.shape[1], weight.shape[0], dtype=torch.float64)
            with torch.no_grad():
                linear.weight.copy_(torch.from_numpy(weight))
                linear.bias.copy_(torch.from_numpy(bias))
            layers += [nn.ReLU(), linear] if k else [linear]
        self.net = nn.Sequential(*layers)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.net(x)


def _as_tensor(obs) -> torch.Tensor:
    return torch.as_tensor(np.asarray(obs), dtype=torch.float64)


class GaussianMLPPolicy(nn.Module):
    """a ~ N(mu(s), sigma^2 I): an MLP mean and a fixed or learned (state-independent) log standard deviation.

    The lab's starter policy (seed 001/002) is ``hidden=(64,)``, ``init="normal"``, ``sigma=sqrt(5)`` fixed.
    """

    def __init__(
        self,
        obs_dim: int,
        act_dim: int,
        hidden: tuple[int, ...],
        init: str,
        sigma: float,
        learn_sigma: bool,
        rng: np.random.Generator,
    ) -> None:
        super().__init__()
        self.mean_net = MLP((obs_dim, *hidden, act_dim), init, rng)
        self.learn_sigma = learn_sigma
        if learn_sigma:
            self.log_std = nn.Parameter(torch.full((act_dim,), float(np.log(sigma)), dtype=torch.float64))
        else:
            self.register_buffer("fixed_std", torch.full((act_dim,), float(sigma), dtype=torch.float64))

    def std(self) -> torch.Tensor:
        """The standard deviation: ``exp(log_std)`` if learned, else exactly ``sigma``."""
        return self.log_std.exp() if self.learn_sigma else self.fixed_std

    def forward(self, obs: torch.Tensor) -> torch.distributions.Normal:
        return torch.distributions.Normal(self.mean_net(obs), self.std(), validate_args=False)

    @staticmethod
    def log_prob_of(distribution: torch.distributions.Normal, actions: torch.Tensor) -> torch.Tensor:
        """Log-density of each row of ``actions`` (unclipped), summed over action dimensions."""
        return distribution.log_prob(actions).sum(-1)

    def log_prob(self, obs: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        return self.log_prob_of(self(obs), actions)

    @staticmethod
    def sample(distribution: torch.distributions.Normal, rng: np.random.Generator) -> np.ndarray:
        """``mu + sigma * eps`` with ``eps`` standard normal from ``rng`` (one draw per action dimension)."""
        mean = distribution.loc.detach().numpy()
        return mean + distribution.scale.detach().numpy() * rng.standard_normal(mean.shape)

    @torch.no_grad()
    def act(self, obs, rng: np.random.Generator) -> np.ndarray:
        """A sampled action (see :meth:`sample`)."""
        return self.sample(self(_as_tensor(obs)), rng)

    @torch.no_grad()
    def act_deterministic(self, obs) -> np.ndarray:
        """The mean action mu(s) (the lab's ``evaluation=True``)."""
        return self.mean_net(_as_tensor(obs)).numpy()


class CategoricalMLPPolicy(nn.Module):
    """pi(a|s) = softmax(logits(s)) over ``n_actions`` discrete actions, logits from an MLP."""

    def __init__(
        self, obs_dim: int, n_actions: int, hidden: tuple[int, ...], init: str, rng: np.random.Generator
    ) -> None:
        super().__init__()
        self.logits_net = MLP((obs_dim, *hidden, n_actions), init, rng)

    def forward(self, obs: torch.Tensor) -> torch.distributions.Categorical:
        return torch.distributions.Categorical(logits=self.logits_net(obs), validate_args=False)

    @staticmethod
    def log_prob_of(distribution: torch.distributions.Categorical, actions: torch.Tensor) -> torch.Tensor:
        return distribution.log_prob(actions)

    def log_prob(self, obs: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        return self.log_prob_of(self(obs), actions)

    @staticmethod
    def sample(distribution: torch.distributions.Categorical, rng: np.random.Generator) -> int:
        """An action drawn with ``rng.choice`` (one uniform draw per call)."""
        probs = distribution.probs.detach().numpy()
        return int(rng.choice(probs.shape[-1], p=probs))

    @torch.no_grad()
    def act(self, obs, rng: np.random.Generator) -> int:
        """A sampled action (see :meth:`sample`)."""
        return self.sample(self(_as_tensor(obs)), rng)

    @torch.no_grad()
    def act_deterministic(self, obs) -> int:
        """The most probable action (argmax of the logits)."""
        return int(self.logits_net(_as_tensor(obs)).argmax())


class ValueMLP(nn.Module):
    """A state-value function v(s) as an MLP with one output (a learned baseline or a critic)."""

    def __init__(self, obs_dim: int, hidden: tuple[int, ...], init: str, rng: np.random.Generator) -> None:
        super().__init__()
        self.net = MLP((obs_dim, *hidden, 1), init, rng)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.net(obs).squeeze(-1)
