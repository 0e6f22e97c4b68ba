"""Self-checks for lab 1 (REINFORCE on the continuous cart-pole): the clip probability, returns-to-go and
standardized returns, and the variance-optimal constant baseline."""

from __future__ import annotations

from collections.abc import Callable
from statistics import NormalDist

import numpy as np

from pglab.algos.reinforce import discounted_returns, standardize
from pglab.analysis.lab01_reinforce_cartpole import ScoreSamples, best_constant_baseline
from pglab.checks import as_array, as_real, close, fail, passed

_PHI = NormalDist().cdf
_CLIP_CASES = ((0.0, 5**0.5, 1.0), (1.0, 5**0.5, 1.0), (3.0, 5**0.5, 1.0), (-2.0, 0.5, 1.0), (0.3, 1.5, 2.0))
"""(mu, sigma, bound) on which ``p_clipped`` is compared with the closed form."""


def _p_clipped(mu: float, sigma: float, bound: float) -> float:
    return _PHI((-bound - mu) / sigma) + 1.0 - _PHI((bound - mu) / sigma)


def exercise_1(p_clipped: Callable[..., float]) -> None:
    """``p_clipped(mu, sigma, bound)`` must equal P(|a| > bound) for a ~ N(mu, sigma^2)."""
    for mu, sigma, bound in _CLIP_CASES:
        got = as_real(1, p_clipped(mu, sigma, bound), f"p_clipped({mu}, {sigma:.3f}, {bound})")
        want = _p_clipped(mu, sigma, bound)
        if close(got, want, 1e-6):
            continue
        where = f"p_clipped(mu={mu}, sigma={sigma:.3f}, bound={bound}) = {got:.4f}, expected {want:.4f}"
        if not 0.0 <= got <= 1.0:
            fail(1, f"{where}: a probability lies in [0, 1].")
        if close(got, 1.0 - want, 1e-6):
            fail(1, f"{where}: you computed P(|a| <= bound), the share that is NOT clipped.")
        if close(got, 1.0 - _PHI((bound - mu) / sigma), 1e-6) or close(
            got, _PHI((-bound - mu) / sigma), 1e-6
        ):
            fail(1, f"{where}: you counted one tail only; |a| > bound means a > bound OR a < -bound.")
        if close(got, _p_clipped(mu, sigma**2, bound), 1e-6):
            fail(1, f"{where}: you divided by the variance sigma^2; standardise with the std sigma.")
        if close(got, _p_clipped(0.0, sigma, bound), 1e-6):
            fail(1, f"{where}: your answer ignores the mean; the bounds become (±bound - mu) / sigma.")
        if close(got, _p_clipped(mu, sigma, 1.0), 1e-6):
            fail(1, f"{where}: your answer ignores `bound` (it uses 1).")
        fail(1, f"{where}. Write it as Φ((-bound - mu)/sigma) + 1 - Φ((bound - mu)/sigma).")
    passed(1, f"P(|a| > 1) = {_p_clipped(0.0, 5**0.5, 1.0):.4f} for mu = 0, sigma^2 = 5.")


def _returns_diagnosis(rewards: np.ndarray, gamma: float, got: np.ndarray) -> str:
    """What a wrong ``returns_to_go`` computed, recognised among the common mistakes."""
    want = discounted_returns(rewards, gamma)
    steps = np.arange(len(rewards))
    forward = np.array([sum(gamma ** (t - k) * rewards[k] for k in range(t + 1)) for t in steps])
    from_start = np.array([sum(gamma**k * rewards[k] for k in range(t, len(rewards))) for t in steps])
    mistakes = (
        (
            want - rewards,
            "v_t must include r_t itself (v_t = r_t + γ v_{t+1}); yours is γ v_{t+1}, off by one.",
        ),
        (np.append(want[1:], 0.0), "off by one: your v_t is v_{t+1} (the return from the NEXT step on)."),
        (want[::-1], "your returns are in reverse order; v_0 (the first entry) sums the whole episode."),
        (forward, "you summed the rewards BEFORE t; the return-to-go sums r_t, r_{t+1}, ... to the end."),
        (np.cumsum(rewards[::-1])[::-1], "you did not discount: each step back multiplies by γ."),
        (from_start, "you discounted from the episode's start (γ^k r_k); discount from t: γ^(k-t) r_k."),
        (np.full(len(rewards), want[0]), "every entry is the whole episode's return; v_t starts at step t."),
    )
    return next((text for wrong, text in mistakes if close(got, wrong, 1e-6)), "")


def exercise_2(
    returns_to_go: Callable[[list[float], float], np.ndarray],
    standardized: Callable[..., np.ndarray],
) -> None:
    """``returns_to_go(rewards, gamma)`` and ``standardized(v, eps)`` against pglab's reference."""
    gamma = 0.9
    cases = {
        "rewards [1, 1, 1, 1]": [1.0, 1.0, 1.0, 1.0],
        "rewards [1, 2, 0, -1, 3]": [1.0, 2.0, 0.0, -1.0, 3.0],
        "six random rewards": list(np.random.default_rng(7).normal(size=6)),
    }
    for label, rewards in cases.items():
        got = as_array(2, returns_to_go(list(rewards), gamma), f"returns_to_go({label})", (len(rewards),))
        want = discounted_returns(rewards, gamma)
        if not close(got, want):
            diagnosis = _returns_diagnosis(np.array(rewards), gamma, got)
            fail(
                2,
                f"returns_to_go({label}, gamma={gamma}) = {np.round(got, 3)}, expected {np.round(want, 3)}"
                + (f": {diagnosis}" if diagnosis else "."),
            )
    v = discounted_returns(cases["six random rewards"], gamma)
    got = as_array(2, standardized(v.copy(), 1e-8), "standardized(v)", v.shape)
    want = standardize(v, 1e-8)
    if not close(got, want, 1e-6):
        what = f"standardized(v) = {np.round(got, 3)}, expected {np.round(want, 3)}"
        if close(got, (v - v.mean()) / (v.std(ddof=1) + 1e-8), 1e-6):
            fail(2, f"{what}: use the population std (numpy's default ddof=0), as seed 002's eq. 2 does.")
        if close(got, v / (v.std() + 1e-8), 1e-6):
            fail(2, f"{what}: subtract the episode's mean before dividing by the std.")
        if close(got, (v - v.mean()) / (v.var() + 1e-8), 1e-6):
            fail(2, f"{what}: you divided by the variance; divide by the standard deviation.")
        fail(2, f"{what}. The result should have mean 0 and (population) std 1.")
    constant = as_array(2, standardized(np.full(4, 3.0), 1e-8), "standardized([3, 3, 3, 3])", (4,))
    if not close(constant, np.zeros(4)):
        fail(
            2, f"standardized([3, 3, 3, 3]) = {constant}: add eps to the std so a constant episode gives 0s."
        )
    passed(2, "returns-to-go and standardized returns match pglab's discounted_returns and standardize.")


def _score_samples(seed: int = 3, episodes: int = 40, parameters: int = 5) -> ScoreSamples:
    """Fixed correlated per-episode score averages with non-zero means (the cart-pole's are too)."""
    rng = np.random.default_rng(seed)
    plain = rng.normal(0.3, 1.0, size=(episodes, parameters))
    weighted = 12.0 * plain + rng.normal(1.0, 2.0, size=(episodes, parameters))
    ones = np.ones(episodes)
    return ScoreSamples(weighted, plain, ones, ones, ones)


def exercise_3(best_baseline: Callable[[ScoreSamples], float]) -> None:
    """``best_baseline(samples)`` must be the B minimising ``total_variance(weighted - B * plain)``."""
    samples = _score_samples()
    got = as_real(3, best_baseline(samples), "best_baseline(samples)")
    want = best_constant_baseline(samples)
    if close(got, want, 1e-6):
        passed(3, f"B* = {want:.3f} on the test samples.")
        return
    what = f"best_baseline(samples) = {got:.4f}, expected {want:.4f}"
    w, p = samples.weighted, samples.plain
    raw = float((w * p).sum() / (p * p).sum())
    if close(got, raw, 1e-6):
        fail(
            3, f"{what}: subtract each parameter's mean over episodes first (a covariance, not a raw moment)."
        )
    if close(got, 1.0 / want, 1e-6):
        fail(3, f"{what}: your ratio is upside down; B* = tr Cov(weighted, plain) / tr Var(plain).")
    if close(got, -want, 1e-6):
        fail(3, f"{what}: wrong sign; d/dB of the variance is -2 tr Cov(w, p) + 2 B tr Var(p).")
    per_parameter = float(np.mean(((w - w.mean(0)) * (p - p.mean(0))).sum(0) / ((p - p.mean(0)) ** 2).sum(0)))
    if close(got, per_parameter, 1e-6):
        fail(
            3, f"{what}: you averaged per-parameter ratios; one B for all parameters divides the two traces."
        )
    fail(3, f"{what}. Set d/dB tr Cov(w - B p) = 0 and solve for B.")
