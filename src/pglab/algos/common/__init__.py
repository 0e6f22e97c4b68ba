"""What more than one algorithm family uses; no module here imports an algorithm module.

- :mod:`~pglab.algos.common.env`: the env factory and the space checks configs run at construction;
- :mod:`~pglab.algos.common.evaluation`: the one deterministic ``evaluate`` (episode ``k`` of run ``seed`` starts
  from ``reset(seed=eval_seed(seed, k))``), the final test and the summaries of tests and periodic evaluations;
- :mod:`~pglab.algos.common.gae`: generalised advantage estimation (PPO, TRPO);
- :mod:`~pglab.algos.common.episodic`: streams, policies and returns of the episodic learners (REINFORCE,
  actor-critic);
- :mod:`~pglab.algos.common.torch_nets`, :mod:`~pglab.algos.common.replay`: MLP, Adam, Polyak averaging, the
  Q-network and the replay buffer (DDPG, SVG(0), NAF, Q-Prop);
- :mod:`~pglab.algos.common.off_policy`: the off-policy config and training loop of DDPG, SVG(0) and NAF;
- :mod:`~pglab.algos.common.sb3_logging`: the episode logger of the Stable-Baselines3 references.

Each module is imported on its own (this file imports none), so a stored run is keyed only by the parts its
algorithm uses.
"""
