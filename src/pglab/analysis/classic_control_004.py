"""Seed 004's comparison: REINFORCE with a learned baseline, one-step actor-critic and PPO on classic control.

The three algorithms are pglab's (:mod:`pglab.algos.reinforce`, :mod:`pglab.algos.actor_critic`,
:mod:`pglab.algos.ppo`) with the hyperparameters of seed 004's code where the reference records them
(``reference/lab_setups.md`` §2); :func:`seed_004_configs` builds them for one environment and a budget.
The figure helpers turn a sweep's episodes table into the numbers seed 004 talks about: the episode at which
a run first "learns" (its 10-episode moving average reaches the env's gymnasium ``reward_threshold``), the
wall-clock it took to get there (failures censored at their budget), and how far each run strays from its
algorithm's mean curve. Nothing here trains anything.
"""

from __future__ import annotations

from dataclasses import dataclass

import gymnasium as gym
import pandas as pd

from pglab.algos.actor_critic import ActorCriticConfig
from pglab.algos.ppo import PPOConfig
from pglab.algos.reinforce import ReinforceConfig

REINFORCE = "REINFORCE + baseline"
ACTOR_CRITIC = "one-step actor-critic"
PPO = "PPO"
ALGORITHMS = (REINFORCE, ACTOR_CRITIC, PPO)
LABEL_SEPARATOR = " | "

#: Seed 004's environments (LunarLander-v2 is LunarLander-v3 in gymnasium 1.x; ``v2`` raises DeprecatedEnv).
ENVIRONMENTS = {"CartPole": "CartPole-v1", "Acrobot": "Acrobot-v1", "LunarLander": "LunarLander-v3"}


@dataclass(frozen=True)
class Budget:
    """Training budget of one environment: episodes for REINFORCE and actor-critic, env steps for PPO.

    ``reinforce_episodes=None`` leaves REINFORCE out at this scale (LunarLander below paper scale: ~1 h a run).
    """

    reinforce_episodes: int | None
    actor_critic_episodes: int
    ppo_timesteps: int

    def describe(self) -> str:
        """The budget in words, for figure titles."""
        reinforce = (
            "" if self.reinforce_episodes is None else f"REINFORCE {self.reinforce_episodes:,} episodes, "
        )
        return f"{reinforce}AC {self.actor_critic_episodes:,}, PPO {self.ppo_timesteps:,} steps"


#: Seed 004's own budgets (reference §2.1-2.3): REINFORCE's fixed grid budget of 3,000 episodes (30,000 on
#: LunarLander), actor-critic's 700 / 250 / 5,000 episodes, PPO's 100k / 100k / 2.048M steps.
SEED_004_BUDGETS = {
    "CartPole": Budget(3_000, 700, 100_000),
    "Acrobot": Budget(3_000, 250, 100_000),
    "LunarLander": Budget(30_000, 5_000, 2_048_000),
}


def reward_threshold(env_name: str) -> float:
    """The env's gymnasium ``reward_threshold`` ("solved"): CartPole-v1 475, Acrobot-v1 -100, LunarLander 200."""
    return float(gym.spec(_env_id(env_name)).reward_threshold)


def _env_id(env_name: str) -> str:
    if env_name not in ENVIRONMENTS:
        raise ValueError(
            f"unknown seed 004 environment {env_name!r}: must be one of {', '.join(ENVIRONMENTS)}"
        )
    return ENVIRONMENTS[env_name]


def seed_004_configs(env_name: str, budget: Budget, test_episodes: int = 100) -> dict[str, object]:
    """The three algorithms of seed 004 on ``env_name`` ({CartPole, Acrobot, LunarLander}) with ``budget``
    (REINFORCE left out if its budget is None).

    REINFORCE (§2.1): softmax policy, learned state-value baseline, one update per episode, no γ^t factor;
    CartPole 4-128-64-2 policy with the 4-64-1 value net as coded, lr 1e-3 / 1e-2; Acrobot 256-128-64 nets,
    lr 1e-3 / 1e-2 (the paper's table); LunarLander 256-128-64 nets, lr 1e-4 for both. Actor-critic (§2.2):
    128-64 nets, lr 1e-4 / 1e-3, γ = 0.99, the I <- γI factor on CartPole and Acrobot only, truncation treated
    as terminal. PPO (§2.3) is pglab's PPO with seed 004's rollout and update sizes (see the notebook for the
    remaining differences: one shared Adam at the policy's lr 1e-3, tanh units, GAE with λ = 1).
    """
    env_id = _env_id(env_name)
    lunar = env_name == "LunarLander"
    wide = (256, 128, 64)
    reinforce = ReinforceConfig(
        env_id=env_id,
        episodes=budget.reinforce_episodes or 1,  # dropped below when None
        hidden_sizes=(128, 64) if env_name == "CartPole" else wide,
        init="uniform",
        learning_rate=1e-4 if lunar else 1e-3,
        gamma=0.99,
        baseline="learned",
        value_hidden_sizes=(64,) if env_name == "CartPole" else wide,
        value_learning_rate=1e-4 if lunar else 1e-2,
        test_episodes=test_episodes,
    )
    actor_critic = ActorCriticConfig(
        env_id=env_id,
        episodes=budget.actor_critic_episodes,
        discount_updates=not lunar,
        test_episodes=test_episodes,
    )
    ppo = PPOConfig(
        env_id=env_id,
        total_timesteps=budget.ppo_timesteps,
        n_steps=16_384 if lunar else 2_000,
        batch_size=32 if env_name == "CartPole" else 256,
        n_epochs=10,
        learning_rate=1e-3,
        gamma=0.99,
        gae_lambda=1.0,
        clip_range=0.2,
        ent_coef=0.01,
        max_grad_norm=1e9,  # seed 004 clips no gradient; PPOConfig needs a finite bound
        hidden_sizes=(128, 64),
        test_episodes=test_episodes,
    )
    configs = {REINFORCE: reinforce, ACTOR_CRITIC: actor_critic, PPO: ppo}
    if budget.reinforce_episodes is None:
        del configs[REINFORCE]
    return configs


def seed_004_arms(budgets: dict[str, Budget]) -> list[tuple[str, str]]:
    """The ``(env, algorithm)`` pairs ``budgets`` trains: all of :data:`ALGORITHMS`, less REINFORCE where its
    budget is None."""
    return [
        (env, algo)
        for env, budget in budgets.items()
        for algo in ALGORITHMS
        if not (algo == REINFORCE and budget.reinforce_episodes is None)
    ]


def sweep_configs(budgets: dict[str, Budget], test_episodes: int = 100) -> dict[str, object]:
    """Every (env, algorithm) of ``budgets`` as one ``run_sweep`` mapping, labelled ``"<env> | <algorithm>"``."""
    return {
        f"{env}{LABEL_SEPARATOR}{algo}": config
        for env, budget in budgets.items()
        for algo, config in seed_004_configs(env, budget, test_episodes).items()
    }


def with_env_and_algorithm(frame: pd.DataFrame) -> pd.DataFrame:
    """``frame`` with ``env`` and ``algorithm`` columns split off its :func:`sweep_configs` ``variant`` labels."""
    parts = frame["variant"].str.split(LABEL_SEPARATOR, regex=False, expand=True)
    if parts.shape[1] != 2:
        raise ValueError(
            f"variant labels must read '<env>{LABEL_SEPARATOR}<algorithm>', got {frame['variant'].iloc[0]!r}"
        )
    return frame.assign(env=parts[0], algorithm=parts[1])


def deviation_from_mean_curve(episodes: pd.DataFrame, window: int = 10) -> pd.Series:
    """Per run (variant, seed): the mean absolute deviation of its ``window``-episode moving average from
    its variant's mean curve (over the episodes every run of the variant has). One number per run whose mean
    is the band width seed 004 calls "variance", so that arms can be compared with an interval over runs."""
    values = {}
    for variant, part in episodes.groupby("variant", sort=False):
        curves = part.pivot_table(index="episode", columns="seed", values="return").dropna()
        smooth = curves.rolling(window, min_periods=window).mean().dropna()
        deviation = smooth.sub(smooth.mean(axis=1), axis=0).abs().mean()
        for seed, value in deviation.items():
            values[(variant, seed)] = float(value)
    return pd.Series(values).rename_axis(["variant", "seed"])


def projected_train_seconds(probe: pd.DataFrame, episodes: int, steps_per_episode: float) -> float:
    """Training seconds of an ``episodes``-episode run at the per-step cost of a shorter ``probe``.

    ``probe`` is the episodes table (``length``, ``wall_s``: cumulative training wall-clock) of one run, or of
    runs trained together in one batch (their ``wall_s`` is the batch's); the cost per run-step is the final
    wall-clock over all their steps, and a run of ``episodes`` episodes of ``steps_per_episode`` steps each
    costs that many steps at that rate.
    """
    if probe.empty:
        raise ValueError("projected_train_seconds: the probe run has no episodes")
    if episodes < 1 or not steps_per_episode > 0:
        raise ValueError(
            f"projected_train_seconds: episodes must be >= 1 and steps_per_episode > 0, got {episodes!r}, "
            f"{steps_per_episode!r}"
        )
    seconds_per_step = float(probe["wall_s"].max()) / float(probe["length"].sum())
    return seconds_per_step * episodes * steps_per_episode
