"""pglab.analysis.stability: reward noise and spread across runs, checked against hand computations."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from pglab.analysis.stability import deviation_from_median, return_noise


def run(variant: str, seed: int, returns: list[float]) -> pd.DataFrame:
    return pd.DataFrame({"variant": variant, "seed": seed, "episode": range(len(returns)), "return": returns})


def test_return_noise_is_the_residual_std_of_the_later_episodes():
    episodes = pd.concat([run("a", 0, [10, 20, 30, 10, 50, 30]), run("b", 1, [5, 5, 5, 5])])
    out = return_noise(episodes, window=2).set_index("variant")
    # run a, trailing 2-episode averages: 10, 15, 25, 20, 30, 40; residuals of episodes 3-5: -10, 20, -10
    residuals = np.array([-10.0, 20.0, -10.0])
    assert out.loc["a", "noise"] == pytest.approx(residuals.std(ddof=1))  # sqrt(300)
    assert out.loc["a", "late_mean"] == pytest.approx(30.0)  # (10 + 50 + 30) / 3
    assert out.loc["a", "relative_noise"] == pytest.approx(np.sqrt(300.0) / 30.0)
    assert out.loc["b", "noise"] == 0.0  # a constant run is not noisy
    # start_fraction 0 keeps every episode: residuals 0, 5, 5, -10, 20, -10
    everything = return_noise(episodes, window=2, start_fraction=0.0).set_index("variant")
    assert everything.loc["a", "noise"] == pytest.approx(np.std([0, 5, 5, -10, 20, -10], ddof=1))


def test_return_noise_ignores_row_order():
    episodes = run("a", 0, [10, 20, 30, 10, 50, 30])
    shuffled = episodes.sample(frac=1.0, random_state=3)
    pd.testing.assert_frame_equal(return_noise(episodes, 2), return_noise(shuffled, 2))


def test_deviation_from_median_per_arm():
    values = pd.Series(
        [1.0, 2.0, 10.0, 7.0, 7.0],
        index=pd.MultiIndex.from_tuples([("a", 0), ("a", 1), ("a", 2), ("b", 0), ("b", 1)]),
        name="final",
    )
    out = deviation_from_median(values)
    # arm a: median 2 -> 1, 0, 8; arm b: median 7 -> 0, 0
    assert out.tolist() == [1.0, 0.0, 8.0, 0.0, 0.0] and out.name == "final"


def test_bad_input():
    with pytest.raises(ValueError, match="return_noise.window must be an int >= 1, got 0"):
        return_noise(run("a", 0, [1, 2]), window=0)
    with pytest.raises(ValueError, match=r"return_noise.start_fraction must be in \[0.0, 1.0\), got 1.0"):
        return_noise(run("a", 0, [1, 2]), window=1, start_fraction=1.0)
    with pytest.raises(ValueError, match=r"lacks columns \['return'\]"):
        return_noise(run("a", 0, [1, 2]).drop(columns="return"), window=1)
    with pytest.raises(TypeError, match=r"indexed by \(arm, run\)"):
        deviation_from_median(pd.Series([1.0, 2.0]))
