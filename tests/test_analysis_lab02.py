"""pglab.analysis.lab02_actor_critic against closed forms: the random walk's v(s) = s/(n+1), hand-computed
targets, and the exact bias and variance of the one-step and Monte-Carlo targets from the middle state."""

from __future__ import annotations

import numpy as np
import pytest

from pglab.analysis.lab02_actor_critic import (
    bias_variance_by_n,
    n_step_return,
    random_walk,
    sample_walks,
    td_target,
)
from pglab.mdp import evaluate_policy


@pytest.mark.parametrize("n_states", [1, 5, 19])
def test_random_walk_values_are_s_over_n_plus_one(n_states):
    values = evaluate_policy(random_walk(n_states), np.ones((n_states, 1))).V
    np.testing.assert_allclose(values, np.arange(1, n_states + 1) / (n_states + 1), atol=1e-12)


def test_sampled_walks_step_by_one_from_the_middle_and_pay_one_on_the_right():
    walks = sample_walks(5, 300, seed=0)
    for walk in walks:
        assert walk.states[0] == 2 and np.all(np.abs(np.diff(walk.states)) == 1)
        assert np.all(walk.rewards[:-1] == 0)
        exit_right = walk.states[-1] == 4 and walk.rewards[-1] == 1
        exit_left = walk.states[-1] == 0 and walk.rewards[-1] == 0
        assert exit_right or exit_left
    lengths = [len(w.states) for w in walks]
    assert lengths == [len(w.states) for w in sample_walks(5, 300, seed=0)]  # same seed, same walks
    assert lengths != [len(w.states) for w in sample_walks(5, 300, seed=1)]


def test_td_target_and_n_step_return_by_hand():
    np.testing.assert_allclose(
        td_target([1.0, 2.0], [10.0, 10.0], [False, True], 0.5), [1.0 + 0.5 * 10.0, 2.0]
    )
    rewards, states, values = [1.0, 0.0, 2.0], [0, 1, 2], np.array([5.0, 7.0, 11.0])
    assert n_step_return(rewards, states, values, 0.5, 1) == 1.0 + 0.5 * 7.0
    assert n_step_return(rewards, states, values, 0.5, 2) == 1.0 + 0.25 * 11.0
    assert n_step_return(rewards, states, values, 0.5, 3) == 1.0 + 0.25 * 2.0  # the episode ended: MC
    assert n_step_return(rewards, states, values, 0.5, 9) == 1.0 + 0.25 * 2.0


def test_bias_and_variance_match_their_exact_values_from_the_middle_state():
    """From C (v = 1/2): the MC return is Bernoulli(1/2), variance 1/4; the TD target is V(B) or V(D) with
    probability 1/2 each, variance ((v(D) - v(B)) / 2)^2 = 1/36 with the true critic, bias = the critic's
    offset with an offset critic; every n-step target is unbiased with the true critic."""
    walks = sample_walks(5, 20_000, seed=3)
    true = np.arange(1, 6) / 6
    exact = bias_variance_by_n(walks, true, 0.5, ns=[1, 2, 4, 1_000])
    assert (exact["bias"].abs() < 4 * exact["bias_se"]).all()
    assert exact["variance"].iloc[0] == pytest.approx(1 / 36, rel=0.05)
    assert exact["variance"].iloc[-1] == pytest.approx(1 / 4, rel=0.05)
    assert exact["variance"].is_monotonic_increasing
    offset = bias_variance_by_n(walks, true + 0.2, 0.5, ns=[1, 1_000])
    assert offset["bias"].iloc[0] == pytest.approx(0.2, abs=4 * offset["bias_se"].iloc[0])
    assert offset["mse"].iloc[0] == pytest.approx(offset["variance"].iloc[0] + 0.2**2, rel=0.05)
