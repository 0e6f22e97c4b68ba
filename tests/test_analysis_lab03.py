"""pglab.analysis.lab03_off_policy against closed forms: episode lengths and returns of the corridor, the
ratio's mean 1, its exact second moment (1 on-policy, a hand-summed series for a one-state MDP, sampling)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pglab.analysis.lab03_off_policy import episode_ratio, is_batches, ratio_moment, sample_episodes
from pglab.envs.corridor import corridor_policy, short_corridor_mdp
from pglab.mdp import TabularMDP


def corridor_start_value(p):
    return (2 * p - 4) / (p * (1 - p))  # Sutton & Barto Example 13.1


def test_corridor_episodes_end_at_the_goal_and_their_mean_return_is_the_exact_value():
    mdp, b = short_corridor_mdp(), corridor_policy(0.5)
    episodes = sample_episodes(mdp, b, 4_000, seed=0)
    for e in episodes[:50]:
        assert e.states[0] == 0 and e.states[-1] == 2 and e.actions[-1] == 1  # the last step is S2 -> G
        assert np.all(e.rewards == -1)
    returns = np.array([e.rewards.sum() for e in episodes])
    se = returns.std(ddof=1) / math.sqrt(len(returns))
    assert abs(returns.mean() - corridor_start_value(0.5)) < 4 * se


def test_ratio_has_mean_one_and_reweights_to_the_target_value():
    mdp, b, pi = short_corridor_mdp(), corridor_policy(0.5), corridor_policy(0.6)
    episodes = sample_episodes(mdp, b, 20_000, seed=1)
    rho = np.array([episode_ratio(pi, b, e.states, e.actions) for e in episodes])
    g = np.array([e.rewards.sum() for e in episodes])
    assert abs(rho.mean() - 1) < 4 * rho.std(ddof=1) / math.sqrt(len(rho))
    assert abs((rho * g).mean() - corridor_start_value(0.6)) < 4 * (rho * g).std(ddof=1) / math.sqrt(len(rho))
    # E_b[rho^2] is finite at p = 0.6 (1.8038): the sample second moment agrees
    assert (rho**2).mean() == pytest.approx(ratio_moment(mdp, pi, b), rel=0.1)


def test_ratio_moment_is_one_on_policy_and_matches_a_geometric_series():
    mdp = short_corridor_mdp()
    assert ratio_moment(mdp, corridor_policy(0.3), corridor_policy(0.3)) == pytest.approx(1.0)
    # one state: action 0 stays, action 1 ends. b = (1/2, 1/2), pi = (q, 1 - q): rho^2 per step 2 q^2 or
    # 2 (1 - q)^2, so E[rho^2] = sum_k (2 q^2 / 2)^k ... = 2(1-q)^2 / 2 / (1 - 2 q^2 / 2) * ... written out:
    # E = sum_k (1/2)^(k+1) (2q)^(2k) (2(1-q))^2 = 2 (1 - q)^2 / (1 - 2 q^2), finite iff q < 1/sqrt(2)
    one = TabularMDP(
        P=np.array([[[1.0]], [[0.0]]]),
        R=np.zeros((1, 2)),
        mu0=np.ones(1),
        features=np.ones((1, 1)),
        gamma=1.0,
    )
    b = np.array([[0.5, 0.5]])
    for q in (0.1, 0.5, 0.7):
        assert ratio_moment(one, np.array([[q, 1 - q]]), b) == pytest.approx(
            2 * (1 - q) ** 2 / (1 - 2 * q**2)
        )
    assert ratio_moment(one, np.array([[0.75, 0.25]]), b) == math.inf
    with pytest.raises(ValueError, match="never takes"):
        ratio_moment(one, np.array([[0.5, 0.5]]), np.array([[1.0, 0.0]]))


def test_is_batches_by_hand():
    frame = is_batches([-1.0, -3.0, -5.0, -7.0, 9.0], [2.0, 0.0, 1.0, 3.0, 1.0], batch=2)
    assert frame["ordinary"].tolist() == [-1.0, (-5.0 - 21.0) / 2]
    assert frame["weighted"].tolist() == [-1.0, -26.0 / 4]
