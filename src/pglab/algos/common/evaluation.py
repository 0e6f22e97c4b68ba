"""One deterministic evaluation for every algorithm, and the summaries of its tests and periodic evaluations.

Seeding rule: evaluation episode ``k`` of training run ``seed`` starts from ``reset(seed=eval_seed(seed, k))``,
so every method trained with a seed is tested from the same start states, disjoint from training seeds.
"""

from __future__ import annotations

from collections.abc import Callable

import gymnasium as gym
import numpy as np
import pandas as pd

from pglab.algos.common.env import make_env
from pglab.seeding import eval_seed

#: Columns of the ``eval`` table of the learners that evaluate periodically.
EVAL_COLUMNS = ["env_steps", "eval_return", "eval_std", "wall_s"]


def evaluate(act: Callable, env: gym.Env, seed: int, episodes: int) -> tuple[list[float], list[int]]:
    """Returns and lengths of ``episodes`` episodes of the deterministic policy ``act`` (obs -> env action) on
    ``env``; episode ``k`` starts from ``reset(seed=eval_seed(seed, k))``."""
    returns, lengths = [], []
    for k in range(episodes):
        obs, _ = env.reset(seed=eval_seed(seed, k))
        total, length, done = 0.0, 0, False
        while not done:
            obs, reward, terminated, truncated, _ = env.step(act(obs))
            total, length, done = total + float(reward), length + 1, terminated or truncated
        returns.append(total)
        lengths.append(length)
    return returns, lengths


def summarize_tests(returns: list[float], lengths: list[int]) -> tuple[dict[str, float], pd.DataFrame]:
    """Scalars ``test_mean_return``/``test_std_return`` (ddof=0)/``test_mean_length`` and the ``test`` table."""
    table = pd.DataFrame({"episode": range(len(returns)), "return": returns, "length": lengths})
    scalars = {
        "test_mean_return": float(np.mean(returns)) if returns else float("nan"),
        "test_std_return": float(np.std(returns)) if returns else float("nan"),
        "test_mean_length": float(np.mean(lengths)) if lengths else float("nan"),
    }
    return scalars, table


def run_tests(
    act: Callable, env_id: str, env_kwargs: tuple, seed: int, episodes: int
) -> tuple[dict[str, float], pd.DataFrame]:
    """The final test of a trained policy: :func:`evaluate` on a fresh env, summarised by :func:`summarize_tests`."""
    env = make_env(env_id, env_kwargs)
    try:
        return summarize_tests(*evaluate(act, env, seed, episodes))
    finally:
        env.close()


def eval_row(returns: list[float], env_steps: int, wall_s: float) -> dict[str, float]:
    """One row of the ``eval`` table: the mean and std (ddof=0) of one periodic evaluation's returns."""
    return {
        "env_steps": env_steps,
        "eval_return": float(np.mean(returns)),
        "eval_std": float(np.std(returns)),
        "wall_s": wall_s,
    }


def eval_frame(rows: list[dict]) -> pd.DataFrame:
    """The ``eval`` table from :func:`eval_row` rows."""
    return pd.DataFrame(rows, columns=EVAL_COLUMNS)


def summarize_evals(eval_rows: list[dict], train_wall_s: float, env_steps: int) -> dict[str, float]:
    """Scalars of a periodically evaluated run: the last evaluation, the best one, and the time per env step."""
    table = eval_frame(eval_rows)
    return {
        "final_eval_return": float(table["eval_return"].iloc[-1]),
        "best_eval_return": float(table["eval_return"].max()),
        "train_wall_s": train_wall_s,
        "env_steps": float(env_steps),
        "s_per_env_step": train_wall_s / env_steps,
    }
