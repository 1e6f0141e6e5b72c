"""The 2D differential-drive navigation simulator (paper section 3.5)."""

from navfail.sim.episodes import Episodes, concatenate, simulate
from navfail.sim.scenarios import SimConfig

__all__ = ["Episodes", "SimConfig", "concatenate", "simulate"]
