"""The channel contract every part of navfail reads: which channels a timestep has, in
which order and unit, the sensor defaults, the motion limit, and what a missing echo is.

A timestep is ``x, y, theta, v, omega`` (pose in m and rad, velocity in m/s and rad/s),
then one range reading per beam (m), where the sensing mode has one the clearance (m),
and, for a monitor that reads the commands, the last command sent to the base
``cmd_v, cmd_omega`` (m/s, rad/s: what the stack commanded at the previous tick, 0 before
the first). A NaN or +inf range is *no echo* and reads as the maximum range, as a real
ultrasound or LiDAR reports a dropped reading; longer readings are clipped to it. Pose
and velocity beyond :data:`MOTION_LIMIT` in magnitude are refused (no robot is a million
metres from its start; beyond that the float32 features would overflow); so are commands.

>>> channel_names(2, clearance=True)
('x', 'y', 'theta', 'v', 'omega', 'r0', 'r1', 'clearance')
>>> channel_names(1, command=True)
('x', 'y', 'theta', 'v', 'omega', 'r0', 'cmd_v', 'cmd_omega')
>>> clean_ranges(np.array([np.nan, 7.0, 1.5]), MAX_RANGE).tolist()
[5.0, 5.0, 1.5]
"""

from __future__ import annotations

import numpy as np

#: The pose and velocity channels, first in every timestep.
MOTION_CHANNELS = ("x", "y", "theta", "v", "omega")
#: Their units.
MOTION_UNITS = ("m", "m", "rad", "m/s", "rad/s")
#: How many leading channels are pose and velocity; the rest are distances.
N_MOTION = len(MOTION_CHANNELS)
#: Largest magnitude accepted for pose (m, rad) and velocity (m/s, rad/s) readings.
MOTION_LIMIT = 1e6
#: The command channels, last in a timestep of a monitor that reads them.
COMMAND_CHANNELS = ("cmd_v", "cmd_omega")
COMMAND_UNITS = ("m/s", "rad/s")
N_COMMAND = len(COMMAND_CHANNELS)
#: The paper's sensors: five range beams at these bearings (deg, 0 ahead), 5 m range.
BEAM_ANGLES_DEG = (-90.0, -45.0, 0.0, 45.0, 90.0)
N_BEAMS = len(BEAM_ANGLES_DEG)
MAX_RANGE = 5.0
#: The beam straight ahead (index into the range channels).
FRONT_SENSOR = 2


def channel_names(n_sensors: int = N_BEAMS, clearance: bool = False,
                  command: bool = False) -> tuple[str, ...]:
    """Raw per-step channels, in order: pose, velocities, one reading per beam, the
    clearance channel where the sensing mode has one, and the commands where read."""
    return (*MOTION_CHANNELS, *(f"r{i}" for i in range(n_sensors)),
            *(("clearance",) if clearance else ()), *(COMMAND_CHANNELS if command else ()))


def channel_units(n_sensors: int = N_BEAMS, clearance: bool = False,
                  command: bool = False) -> tuple[str, ...]:
    """The unit of each of :func:`channel_names`' channels."""
    return (*MOTION_UNITS, *("m",) * n_sensors, *(("m",) if clearance else ()),
            *(COMMAND_UNITS if command else ()))


def clean_ranges(r: np.ndarray, max_range: float) -> np.ndarray:
    """Distances by the contract: no echo (NaN, +inf) and beyond the maximum range read
    as the maximum range."""
    return np.minimum(np.nan_to_num(r, nan=max_range, posinf=max_range), max_range)
