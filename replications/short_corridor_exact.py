# ---
# jupyter:
#   jupytext:
#     notebook_metadata_filter: -jupytext.text_representation.jupytext_version,-jupytext.text_representation.format_version
#     text_representation:
#       extension: .py
#       format_name: percent
#   kernelspec:
#     display_name: Python (pglab)
#     language: python
#     name: python3
# ---

# %% [markdown]
# # Short corridor: the exact value of a stochastic policy (Sutton & Barto Fig. 13.1)
# Source: seed 000 (its first example, the short corridor with switched actions) and Sutton & Barto,
# *Reinforcement Learning* 2nd ed., Example 13.1 / Figure 13.1. Every number here is exact (a linear solve
# of the corridor's model in `pglab.mdp`), so the claims are checked at every scale.
#
# The corridor has three cells and a goal; in the second cell the actions are reversed. All cells share one
# feature, so a policy can only choose one probability p of going right, everywhere. An ε-greedy policy
# (what action-value methods such as Q-learning express) is stuck with p = ε/2 or 1 − ε/2; the best
# stochastic policy is far better.

# %% tags=["parameters"]
from pglab.experiment import scaled

GRID_POINTS = scaled(smoke=2_001, default=20_001, paper=200_001)  # resolution of the p grid only
EPSILON = 0.1  # the ε of the ε-greedy points in Fig. 13.1

# %%
import numpy as np
import pandas as pd

from pglab.envs.corridor import corridor_policy, short_corridor_mdp
from pglab.mdp import behaviour_distribution, evaluate_policy, uniform_policy
from pglab.notebook import markdown, start_notebook
from pglab.plots import line_plot

nb = start_notebook("short_corridor_exact")
out, claims = nb.out, nb.claims
mdp = short_corridor_mdp(gamma=1.0)
d_b = behaviour_distribution(mdp, uniform_policy(mdp))  # uniform-random behaviour, restarted at S0

# %% [markdown]
# ## v(S0) and the excursion objective J_b as functions of p
# `v_p(S0)` is the start-state value; `J_b(p) = Σ_s d_b(s) v_p(s)` weights the cells by how often a
# uniform-random behaviour policy visits them (the objective of the off-policy methods in seed 000).

# %%
p_grid = np.linspace(0.0, 1.0, GRID_POINTS)[1:-1]  # p = 0 or 1 never reaches the goal (v = -inf)
values = np.array([evaluate_policy(mdp, corridor_policy(p)).V for p in p_grid])
v_start = values[:, 0]
j_b = values @ d_b
closed_form = (2 * p_grid - 4) / (p_grid * (1 - p_grid))

best = int(np.argmax(v_start))
best_j = int(np.argmax(j_b))
p_star, v_star = p_grid[best], v_start[best]
eps_values = {p: evaluate_policy(mdp, corridor_policy(p)).V[0] for p in (EPSILON / 2, 1 - EPSILON / 2)}

curves = pd.concat(
    [
        pd.DataFrame({"p (probability of right)": p_grid, "value": v_start, "objective": "v(S0)"}),
        pd.DataFrame(
            {"p (probability of right)": p_grid, "value": j_b, "objective": "J_b (uniform behaviour)"}
        ),
    ]
)
line_plot(
    curves[curves["value"] > -100],
    out / "fig_13_1_value_vs_p",
    title="Short corridor, S&B Fig. 13.1: exact value of Pr(right) = p",
    x="p (probability of right)",
    y="value",
    hue="objective",
    xlabel="probability of right action p",
    ylabel="value (expected return, γ = 1)",
    points=[
        (p_star, v_star, f"optimum p={p_star:.4f}, v={v_star:.3f}"),
        *[(p, v, f"ε-greedy p={p:.2f}: {v:.1f}") for p, v in eps_values.items()],
    ],
    vlines=[(p_grid[best_j], f"argmax J_b = {p_grid[best_j]:.4f}")],
    ylim=(-100, 0),
)
print(f"optimum p* = {p_star:.5f}, v* = {v_star:.4f}; argmax J_b = {p_grid[best_j]:.5f}")
print({f"{p:.2f}": round(v, 2) for p, v in eps_values.items()})

# %% [markdown]
# ## Claims
# Every claim is a `check`: an exact linear solve against a closed form or a number of the book (no runs, so
# no intervals); each holds or fails at every scale.

# %%
resolution = 1.0 / (GRID_POINTS - 1)  # p is known to the grid step only
closed_form_error = float(np.max(np.abs(v_start / closed_form - 1)))
p_j = float(p_grid[best_j])
CHECKS = [  # id, source, statement, expected, measured, holds
    ("closed_form", "S&B Example 13.1", "the linear solve of the model equals v_p(S0) = (2p-4)/(p(1-p))",
     "max relative difference < 1e-10", closed_form_error, closed_form_error < 1e-10),
    ("optimum_p", "S&B Fig. 13.1", "the best stochastic policy goes right with probability 2 - sqrt(2)",
     f"{2 - np.sqrt(2):.4f} (± grid step {resolution:.1e})", float(p_star),
     abs(p_star - (2 - np.sqrt(2))) <= resolution),
    ("optimum_value", "S&B Fig. 13.1", "its value is v*(S0) = -(6 + 4 sqrt(2))", "-11.657 ± 0.001",
     float(v_star), abs(v_star + 6 + 4 * np.sqrt(2)) < 1e-3),
    *[(f"eps_greedy_{p:.2f}", "S&B Fig. 13.1",
       f"ε-greedy (ε = {EPSILON}) with p = {p:.2f} is far worse than the best stochastic policy",
       f"{value} (to 0.05)", float(eps_values[p]), abs(eps_values[p] - value) < 0.05)
      for p, value in ((1 - EPSILON / 2, -44.2), (EPSILON / 2, -82.1))],
    ("excursion_argmax", "seed 000 (short corridor); reference §4.2",
     "under uniform behaviour the excursion objective J_b peaks at a different p than v(S0)",
     f"0.5917 (± max(1e-4, grid step {resolution:.1e}))", p_j, abs(p_j - 0.5917) <= max(1e-4, resolution)),
]  # fmt: skip
for id_, source, statement, expected, measured, holds in CHECKS:
    claims.check(
        id_, source=source, statement=statement, expected=expected, measured=measured, holds=bool(holds)
    )
nb.finish()

# %% [markdown]
# ## Discussion

# %%
held = sum(c.verdict == "holds" for c in claims.items)
markdown(
    f"**{held} of {len(claims.items)} checks hold.** The best policy goes right with probability"
    f" {p_star:.4f} (2 − √2 = {2 - np.sqrt(2):.4f}) and is worth {v_star:.2f} from S0, while the two ε-greedy"
    f" policies (ε = {EPSILON}) are worth {eps_values[1 - EPSILON / 2]:.1f} and {eps_values[EPSILON / 2]:.1f}"
    " (Sutton & Barto: −11.6, −44, −82). The excursion objective of the off-policy methods in seed 000 peaks"
    f" slightly later, at p = {p_grid[best_j]:.4f}, because it weights cells by the behaviour policy's visits"
    ' (½, ⅓, ⅙) instead of starting in S0; seed 000\'s "learns ≈ 0.6" refers to this objective. Shangtong'
    " Zhang's public figure code charges 0 on the step into the goal in its simulator but −1 in its closed"
    " form; pglab charges −1 on every step, as the book does."
)
