"""The paper's dataset and window figures (sections 3.5, 4.3, 5.11): the targets the
simulator is calibrated to, printed beside every dataset summary (never used as results)."""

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


#: Sections 3.5 and 4.3: windows of the primary dataset.
PRIMARY_WINDOWS = {
    "candidate_windows": 294_000,
    "candidate_shares": {"normal": 0.9215, "path_deviation": 0.0394, "near_miss": 0.0391,
                         "collision": 0.0},
    "subsampled_windows": 53_088,
    "subsampled_normal": 30_000,
    "subsampled_failure": 23_088,
}

def implied_failure_windows() -> dict[str, int]:
    """Path-deviation and near-miss windows as section 3.5 implies them: its 294,000
    candidate windows times its rounded shares (the paper prints no such counts). They
    sum to 23,079, not the 23,088 failure windows of section 4.3, because the shares are
    rounded; subsampling keeps every failure window, so they stand for both.

    >>> implied_failure_windows()
    {'path_deviation': 11584, 'near_miss': 11495}
    """
    w = PRIMARY_WINDOWS
    return {k: round(w["candidate_windows"] * w["candidate_shares"][k])
            for k in ("path_deviation", "near_miss")}


#: Section 5.11: windows of the collision-inclusive dataset.
COLLISION_WINDOWS = {"candidate_windows": 60_114,  # "60,114 windows"
                     "collision_windows": 1_341,
                     "failure_rate": 0.148}


def window_reference(name: str) -> dict | None:
    """The paper's window figures for a data config name, or None."""
    return {"sim": PRIMARY_WINDOWS, "sim_collision": COLLISION_WINDOWS}.get(name)


def dataset_reference(name: str) -> dict | None:
    """The paper's dataset figures for a data config name, or None if it has none."""
    return {"sim": PRIMARY_DATASET, "sim_collision": COLLISION_DATASET}.get(name)
