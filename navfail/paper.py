"""Figures the paper reports, for side-by-side comparison (never used as results)."""

from __future__ import annotations

#: Section 3.5: the primary dataset (2,000 episodes).
PRIMARY_DATASET = {
    "episodes": 2000,
    "timesteps": 1_000_000,  # "approximately"
    "shares": {"normal": 0.9505, "path_deviation": 0.0289, "near_miss": 0.0206,
               "collision": 0.0},
    "episodes_in_contact": 0,
}

#: Section 5.11: the collision-inclusive dataset (600 episodes).
COLLISION_DATASET = {
    "episodes": 600,
    "timesteps": 188_728,
    "shares": {"normal": 0.9253, "path_deviation": 0.0348, "near_miss": 0.0393,
               "collision": 0.0006},
    "episodes_in_contact": 108,
}


def dataset_reference(name: str) -> dict | None:
    """The paper's dataset figures for a data config name, or None if it has none."""
    return {"sim": PRIMARY_DATASET, "sim_collision": COLLISION_DATASET}.get(name)
