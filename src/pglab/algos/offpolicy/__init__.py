"""The off-policy linear actor-critics of seed 000 (Off-PAC(lambda), GAC(lambda), Q-learning): on tabular envs with
their exact models (:mod:`~pglab.algos.offpolicy.tabular`, which holds the learner and its equations) and on
tile-coded Mountain Car and Pendulum (:mod:`~pglab.algos.offpolicy.control`)."""

from pglab.algos.offpolicy.tabular import (
    CRITICS,
    GACConfig,
    LinearOffPolicyActorCritic,
    OffPACConfig,
    QLearningConfig,
    make_tabular_env,
)

__all__ = [
    "CRITICS",
    "GACConfig",
    "LinearOffPolicyActorCritic",
    "OffPACConfig",
    "QLearningConfig",
    "make_tabular_env",
]
