"""REINFORCE with the baselines of seed 002: the single-run algorithm (:mod:`~pglab.algos.reinforce.single`) and
the batched engines that train many runs of it in lockstep: on the continuous cart-pole
(:mod:`~pglab.algos.reinforce.batched`) and on Discrete-action envs (:mod:`~pglab.algos.reinforce.discrete`)."""

from pglab.algos.common.episodic import discounted_returns
from pglab.algos.reinforce.single import BASELINES, ReinforceConfig, seed_002_variants, standardize

__all__ = ["BASELINES", "ReinforceConfig", "discounted_returns", "seed_002_variants", "standardize"]
