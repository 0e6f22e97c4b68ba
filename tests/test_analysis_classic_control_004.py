"""Seed 004's configs and figure numbers: thresholds from gymnasium, first-learning episodes, run spread."""

from __future__ import annotations

import re

import pandas as pd
import pytest

from pglab.analysis.classic_control_004 import (
    ACTOR_CRITIC,
    ALGORITHMS,
    PPO,
    REINFORCE,
    SEED_004_BUDGETS,
    reward_threshold,
    seed_004_configs,
)


def _table(returns_by_run: dict[tuple[str, int], list[float]]) -> pd.DataFrame:
    rows = [
        {"variant": v, "seed": s, "episode": i, "return": r, "wall_s": 0.5 * (i + 1)}
        for (v, s), returns in returns_by_run.items()
        for i, r in enumerate(returns)
    ]
    return pd.DataFrame(rows)


def test_thresholds_are_gymnasiums_solved_values():
    assert [reward_threshold(e) for e in ("CartPole", "Acrobot", "LunarLander")] == [475.0, -100.0, 200.0]
    with pytest.raises(ValueError, match="'Pong'.*CartPole, Acrobot, LunarLander"):
        reward_threshold("Pong")


@pytest.mark.parametrize("env_name", ["CartPole", "Acrobot", "LunarLander"])
def test_configs_follow_seed_004_and_build_on_every_env(env_name):
    configs = seed_004_configs(env_name, SEED_004_BUDGETS[env_name])
    assert list(configs) == [REINFORCE, ACTOR_CRITIC, PPO]
    reinforce, actor_critic, ppo = configs.values()
    assert reinforce.baseline == "learned" and reinforce.gamma == actor_critic.gamma == ppo.gamma == 0.99
    assert actor_critic.discount_updates == (env_name != "LunarLander")  # seed 004 drops I on LunarLander
    assert ppo.batch_size == (32 if env_name == "CartPole" else 256) and ppo.ent_coef == 0.01


def test_sweep_labels_split_back_into_env_and_algorithm():
    from pglab.analysis.classic_control_004 import Budget, sweep_configs, with_env_and_algorithm

    configs = sweep_configs({"CartPole": Budget(1, 1, 100), "Acrobot": Budget(1, 1, 100)}, test_episodes=1)
    assert len(configs) == 6 and configs["Acrobot | PPO"].env_id == "Acrobot-v1"
    split = with_env_and_algorithm(pd.DataFrame({"variant": list(configs)}))
    assert list(zip(split["env"], split["algorithm"], strict=True))[:3] == [
        ("CartPole", a) for a in ALGORITHMS
    ]
    with pytest.raises(ValueError, match=re.escape("must read '<env> | <algorithm>', got 'PPO'")):
        with_env_and_algorithm(pd.DataFrame({"variant": ["PPO"]}))


def test_deviation_from_mean_curve_per_run():
    from pglab.analysis.classic_control_004 import deviation_from_mean_curve

    episodes = _table({("a", 0): [0, 0, 0], ("a", 1): [4, 4, 4], ("b", 0): [5, 5, 5], ("b", 1): [5, 5, 5]})
    out = deviation_from_mean_curve(episodes, window=2)
    # a: mean curve 2, each run 2 away; b: identical runs, no deviation
    assert out.loc[("a", 0)] == 2.0 and out.loc[("a", 1)] == 2.0 and out.loc[("b", 0)] == 0.0


def test_a_budget_of_none_leaves_reinforce_out():
    from pglab.analysis.classic_control_004 import Budget, seed_004_arms, sweep_configs

    budgets = {"CartPole": Budget(1, 1, 100), "LunarLander": Budget(None, 2, 300)}
    assert list(sweep_configs(budgets, test_episodes=1)) == [
        "CartPole | REINFORCE + baseline",
        "CartPole | one-step actor-critic",
        "CartPole | PPO",
        "LunarLander | one-step actor-critic",
        "LunarLander | PPO",
    ]
    assert seed_004_arms(budgets) == [
        ("CartPole", REINFORCE),
        ("CartPole", ACTOR_CRITIC),
        ("CartPole", PPO),
        ("LunarLander", ACTOR_CRITIC),
        ("LunarLander", PPO),
    ]
    assert budgets["LunarLander"].describe() == "AC 2, PPO 300 steps"
    assert budgets["CartPole"].describe() == "REINFORCE 1 episodes, AC 1, PPO 100 steps"


def test_projected_time_scales_the_probe_cost_per_step():
    from pglab.analysis.classic_control_004 import projected_train_seconds

    # 3 episodes, 10 + 20 + 30 = 60 steps in 1.2 s: 0.02 s per step; 1,000 episodes of 50 steps = 50,000 steps
    probe = pd.DataFrame({"length": [10, 20, 30], "wall_s": [0.2, 0.6, 1.2]})
    assert projected_train_seconds(probe, episodes=1_000, steps_per_episode=50.0) == pytest.approx(1_000.0)
    # a batch of two runs trained together: 60 + 40 run-steps in the batch's 1.2 s, 0.012 s per run-step
    batch = pd.concat([probe, pd.DataFrame({"length": [15, 25], "wall_s": [0.5, 1.1]})])
    assert projected_train_seconds(batch, episodes=1_000, steps_per_episode=50.0) == pytest.approx(600.0)
    with pytest.raises(ValueError, match="steps_per_episode > 0, got 1000, 0.0"):
        projected_train_seconds(probe, episodes=1_000, steps_per_episode=0.0)
    with pytest.raises(ValueError, match="no episodes"):
        projected_train_seconds(probe.iloc[:0], episodes=1, steps_per_episode=1.0)
