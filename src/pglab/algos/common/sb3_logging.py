"""The training-episode log of the Stable-Baselines3 references, in pglab's ``episodes`` table."""

from __future__ import annotations

import time

import numpy as np
import pandas as pd
from stable_baselines3.common.callbacks import BaseCallback

from pglab.results import episodes_frame


class EpisodeLogger(BaseCallback):
    """Log return, length, total env steps and wall-clock (since training start) of every training episode.

    Returns are summed from the rewards the env hands SB3 at each step, before PPO adds its time-limit
    bootstrap to them; ``progress`` shows a tqdm bar over env steps.
    """

    def __init__(self, progress: bool = False):
        super().__init__()
        self.progress = progress
        self.log: dict[str, list] = {"return": [], "length": [], "env_steps": [], "wall_s": []}

    def _on_training_start(self) -> None:
        n_envs = self.training_env.num_envs
        self._return, self._length = np.zeros(n_envs), np.zeros(n_envs, np.int64)
        self._bar = None
        if self.progress:
            from tqdm.auto import tqdm

            self._bar = tqdm(
                total=self.locals["total_timesteps"], desc=type(self.model).__name__, unit="step"
            )
        self._t0 = time.perf_counter()

    def _on_step(self) -> bool:
        self._return += self.locals["rewards"]
        self._length += 1
        for i in np.flatnonzero(self.locals["dones"]):
            self.log["return"].append(float(self._return[i]))
            self.log["length"].append(int(self._length[i]))
            self.log["env_steps"].append(self.num_timesteps)
            self.log["wall_s"].append(time.perf_counter() - self._t0)
            self._return[i], self._length[i] = 0.0, 0
        if self._bar is not None:
            self._bar.update(self.training_env.num_envs)
        return True

    def _on_training_end(self) -> None:
        if self._bar is not None:
            self._bar.close()

    def episodes(self) -> pd.DataFrame:
        log = self.log
        return episodes_frame(log["return"], log["length"], log["wall_s"], env_steps=log["env_steps"])
