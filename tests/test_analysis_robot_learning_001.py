"""pglab.analysis.robot_learning_001: the plateau rules, checked on short return sequences computed by hand."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from pglab.analysis.robot_learning_001 import (
    local_slope,
    overall_slope,
    plateau_between,
    plateau_near,
    plateau_profile,
    plateau_table,
)

# 12 episodes in blocks of 2: climb 0 -> 10, flat at 10 (episodes 4-7), climb again to 20
STAIRS = np.array([0, 2, 4, 6, 10, 10, 10, 10, 14, 16, 18, 20], dtype=float)


def test_slopes_are_block_mean_differences_per_episode():
    # blocks [2, 4) = (4, 6) -> 5 and [4, 6) = (10, 10) -> 10: (10 - 5) / 2
    assert local_slope(STAIRS, 4, 2) == 2.5
    # blocks [4, 6) -> 10 and [6, 8) -> 10: flat
    assert local_slope(STAIRS, 6, 2) == 0.0
    # first block (0, 2) -> 1, last block (18, 20) -> 19, centres 10 episodes apart: 18 / 10
    assert overall_slope(STAIRS, 2) == pytest.approx(1.8)


def test_plateau_near_looks_within_reach_only():
    # centre 6 has slope 0 <= 0.25 * 1.8; centres 3 and 9 have (8 - 3) / 2 = 2.5 and (17 - 12) / 2 = 2.5
    assert plateau_near(STAIRS, 6, width=2, reach=0, fraction=0.25)
    assert not plateau_near(STAIRS, 3, width=2, reach=0, fraction=0.25)
    assert not plateau_near(STAIRS, 9, width=2, reach=0, fraction=0.25)
    # from 9, reach 3 includes centre 6
    assert plateau_near(STAIRS, 9, width=2, reach=3, fraction=0.25)
    # a window that would leave the run is not considered (centre 11 needs episodes 11-12)
    assert not plateau_near(STAIRS, 100, width=2, reach=5, fraction=0.25)


def test_plateau_between_compares_the_two_end_blocks():
    # block [4, 6) -> 10, block [6, 8) -> 10: slope 0 over 2 episodes
    assert plateau_between(STAIRS, 4, 8, width=2, fraction=0.25)
    # block [0, 2) -> 1, block [6, 8) -> 10: 9 / 6 = 1.5 > 0.25 * 1.8, but <= 0.9 * 1.8 = 1.62
    assert not plateau_between(STAIRS, 0, 8, width=2, fraction=0.25)
    assert plateau_between(STAIRS, 0, 8, width=2, fraction=0.9)
    with pytest.raises(ValueError, match=r"plateau_between.end must be an int in \[4, 12\], got 3"):
        plateau_between(STAIRS, 0, 3, width=2, fraction=0.25)


def test_a_run_without_progress_has_no_plateau():
    falling = STAIRS[::-1].copy()
    assert overall_slope(falling, 2) < 0
    assert not plateau_near(falling, 6, width=2, reach=6, fraction=0.25)
    assert not plateau_between(falling, 4, 8, width=2, fraction=0.25)


def test_table_and_profile_per_run():
    episodes = pd.concat(
        [
            pd.DataFrame({"episode": range(12), "return": STAIRS, "variant": "a", "seed": 0}),
            pd.DataFrame({"episode": range(12), "return": STAIRS[::-1], "variant": "a", "seed": 1}),
        ]
    )
    table = plateau_table(episodes, near=(6, 3), between=(4, 8), width=2, reach=0, fraction=0.25)
    assert table[["near_6", "near_3", "between_4_8"]].to_numpy().tolist() == [[1, 0, 1], [0, 0, 0]]
    profile = plateau_profile(episodes, width=2, fraction=0.25, step=2).set_index("episode")
    # centres 2, 4, 6, 8, 10; only seed 0 at centre 6 is flat: fraction 1/2 there, 0 elsewhere
    assert profile["plateau_fraction"].to_dict() == {2: 0.0, 4: 0.0, 6: 0.5, 8: 0.0, 10: 0.0}
    assert set(profile["runs"]) == {2}


def test_bad_input_names_the_field():
    with pytest.raises(ValueError, match=r"plateau_near.fraction must be in \[0.0, 1.0\], got 1.5"):
        plateau_near(STAIRS, 6, width=2, reach=0, fraction=1.5)
    with pytest.raises(TypeError, match="local_slope.width must be an int, got float 2.0"):
        local_slope(STAIRS, 4, 2.0)
