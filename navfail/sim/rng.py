"""Counter-based random numbers shared by the compiled kernel and the NumPy oracle.

Every random number of an episode is a pure function of ``(key, stream, index)``:
the episode key comes from ``numpy.random.SeedSequence(seed, spawn_key=(k,))``,
so episode ``k`` draws the same numbers whichever thread runs it or however the
work is chunked. The mixer is SplitMix64's finaliser applied twice.

>>> import numpy as np
>>> u = uniform_np(np.uint64(7), 0, np.arange(4, dtype=np.uint64))
>>> bool(np.all((u > 0) & (u <= 1)))
True
>>> bool(uniform_np(np.uint64(7), 0, np.arange(4, dtype=np.uint64))[2] == uniform(7, 0, 2))
True
"""

from __future__ import annotations

import numba as nb
import numpy as np

STREAM_SENSOR_NOISE = 1
STREAM_DROPOUT = 2
STREAM_DRIFT = 3
STREAM_OBSTACLES = 4
STREAM_EPISODE = 5
STREAM_CLEARANCE = 6
STREAM_CROSSERS = 7  # hazard F1: the moving discs of an episode (episode key)
STREAM_GLASS = 8  # hazard F2: which obstacles of a map are glass (layout key)
STREAM_TRAPS = 9  # hazard F4: the trap templates of a map (layout key)
STREAM_DYNAMICS = 10  # hazard F3: an episode's command delay and traction (episode key)
STREAM_ODOMETRY = 11  # control C2: an episode's odometry errors (episode key)

_GOLDEN = 0x9E3779B97F4A7C15
_M1 = 0xBF58476D1CE4E5B9
_M2 = 0x94D049BB133111EB
_INV53 = 1.0 / 9007199254740992.0  # 2**-53


@nb.njit(cache=True, inline="always")
def _mix(z: np.uint64) -> np.uint64:
    z = (z ^ (z >> np.uint64(30))) * np.uint64(_M1)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(_M2)
    return z ^ (z >> np.uint64(31))


@nb.njit(cache=True)
def uniform(key: int, stream: int, index: int) -> float:
    """A uniform number in (0, 1] for ``(key, stream, index)`` (compiled, scalar)."""
    c = (np.uint64(stream) << np.uint64(40)) + np.uint64(index) + np.uint64(1)
    z = _mix(np.uint64(key) ^ _mix(c * np.uint64(_GOLDEN)))
    return float((z >> np.uint64(11)) + np.uint64(1)) * _INV53


@nb.njit(cache=True)
def normal(key: int, stream: int, index: int) -> float:
    """A standard normal number (Box-Muller over indices ``2i`` and ``2i+1``)."""
    u1 = uniform(key, stream, 2 * index)
    u2 = uniform(key, stream, 2 * index + 1)
    return np.sqrt(-2.0 * np.log(u1)) * np.cos(2.0 * np.pi * u2)


def _mix_np(z: np.ndarray) -> np.ndarray:
    z = (z ^ (z >> np.uint64(30))) * np.uint64(_M1)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(_M2)
    return z ^ (z >> np.uint64(31))


def uniform_np(key: np.uint64 | int, stream: int, index: np.ndarray) -> np.ndarray:
    """Vectorised NumPy twin of :func:`uniform` (independent code, used by the oracle)."""
    idx = np.atleast_1d(np.asarray(index, dtype=np.uint64))
    with np.errstate(over="ignore"):
        c = (np.uint64(stream) << np.uint64(40)) + idx + np.uint64(1)
        z = _mix_np(np.uint64(key) ^ _mix_np(c * np.uint64(_GOLDEN)))
    return ((z >> np.uint64(11)) + np.uint64(1)).astype(np.float64) * _INV53


def normal_np(key: np.uint64 | int, stream: int, index: np.ndarray) -> np.ndarray:
    """Vectorised NumPy twin of :func:`normal`."""
    idx = np.atleast_1d(np.asarray(index, dtype=np.uint64))
    u1 = uniform_np(key, stream, 2 * idx)
    u2 = uniform_np(key, stream, 2 * idx + np.uint64(1))
    return np.sqrt(-2.0 * np.log(u1)) * np.cos(2.0 * np.pi * u2)


def layout_keys(layout_seed: int, layout_ids: np.ndarray) -> np.ndarray:
    """Per-layout 64-bit keys: layout ``k`` uses ``SeedSequence(layout_seed, spawn_key=(1, k))``.

    A key space of its own (episode keys have a one-element spawn key), so a
    shared map never reuses an episode's random numbers.
    """
    ids = np.asarray(layout_ids, dtype=np.int64)
    return np.array(
        [np.random.SeedSequence(layout_seed, spawn_key=(1, int(k))).generate_state(1, np.uint64)[0]
         for k in ids],
        dtype=np.uint64,
    )


def episode_keys(seed: int, episode_ids: np.ndarray) -> np.ndarray:
    """Per-episode 64-bit keys: episode ``k`` uses ``SeedSequence(seed, spawn_key=(k,))``.

    This equals child ``k`` of ``SeedSequence(seed).spawn(n)`` for any ``n > k``.
    """
    ids = np.asarray(episode_ids, dtype=np.int64)
    return np.array(
        [np.random.SeedSequence(seed, spawn_key=(int(k),)).generate_state(1, np.uint64)[0]
         for k in ids],
        dtype=np.uint64,
    )
