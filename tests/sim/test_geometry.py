import math

import numpy as np
import pytest

from navfail.sim import kernels
from tests.oracles import sim_reference as reference


@pytest.mark.parametrize(
    ("p", "u", "c", "r", "expected"),
    [
        ((0, 0), (1, 0), (5, 0), 1.0, 4.0),  # head-on
        ((0, 0), (-1, 0), (5, 0), 1.0, math.inf),  # circle behind
        ((0, 0), (1, 0), (5, 2), 1.0, math.inf),  # passes above
        ((0, 0), (1, 0), (5, 1), 1.0, 5.0),  # tangent at (5, 1)
        ((0, 0), (1, 0), (3, 0.6), 1.0, 3.0 - 0.8),  # chord: sqrt(1 - 0.36) = 0.8
        ((5, 0.5), (1, 0), (5, 0), 1.0, 0.0),  # origin inside the circle
        ((0, 0), (math.sqrt(0.5), math.sqrt(0.5)), (3, 3), 1.0, math.hypot(3, 3) - 1.0),
    ],
)
def test_ray_circle_hand_cases(p, u, c, r, expected):
    got = kernels.ray_circle(p[0], p[1], u[0], u[1], c[0], c[1], r)
    assert got == pytest.approx(expected, abs=1e-12)
    off = 1000.0  # keep the reference's walls far away
    ref = reference.ray_distances(np.array(p, float) + off, np.array([u], float),
                                  np.array([[c[0] + off, c[1] + off, r]]), 1e9, 1e9)[0]
    if math.isinf(expected):
        assert ref >= off - 1e-9  # only a wall, far away
    else:
        assert ref == pytest.approx(expected, abs=1e-12)


@pytest.mark.parametrize(
    ("p", "angle_deg", "expected"),
    [
        ((1, 1), 0, 19.0),
        ((1, 1), 90, 19.0),
        ((1, 1), 180, 1.0),
        ((1, 1), -90, 1.0),
        ((10, 10), 45, 10 * math.sqrt(2)),
        ((2, 10), 135, 2 * math.sqrt(2)),  # hits x = 0 first
        ((20, 5), 0, 0.0),  # on the wall, facing out
    ],
)
def test_ray_walls_hand_cases(p, angle_deg, expected):
    a = math.radians(angle_deg)
    assert kernels.ray_walls(p[0], p[1], math.cos(a), math.sin(a), 20.0) == pytest.approx(
        expected, abs=1e-9)


def test_true_ranges_cap_at_max_range_and_see_nearest():
    g = np.zeros(40)
    from navfail.sim import slots as L

    g[L.G_ARENA] = 20.0
    g[L.G_MAX_RANGE] = 5.0
    g[L.G_WALLS] = 1.0
    obstacles = np.array([[4.0, 1.0, 0.5], [2.0, 1.0, 0.5]])
    angles = np.deg2rad(np.array([-90.0, 0.0, 90.0]))
    out = np.zeros(3)
    kernels.true_ranges(1.0, 1.0, 0.0, obstacles, 2, g, angles, out)
    assert out == pytest.approx([1.0, 0.5, 5.0])  # right wall at y=0, nearer circle, cap
    g[L.G_WALLS] = 0.0  # without walls the wall at y=0 is not seen
    kernels.true_ranges(1.0, 1.0, 0.0, obstacles, 2, g, angles, out)
    assert out == pytest.approx([5.0, 0.5, 5.0])


def test_min_surface_distance_and_path_deviation():
    from navfail.sim import SimConfig

    g = SimConfig().global_vector()  # no walls by default
    obstacles = np.array([[3.0, 4.0, 1.0], [10.0, 10.0, 2.0]])
    assert kernels.min_surface_distance(0.0, 0.0, obstacles, 2, g) == pytest.approx(4.0)
    assert kernels.min_surface_distance(0.0, 0.0, obstacles, 1, g) == pytest.approx(4.0)
    gw = SimConfig.from_dict({"world": {"walls": True}}).global_vector()
    assert kernels.min_surface_distance(1.0, 2.0, obstacles, 2, gw) == pytest.approx(1.0)
    assert kernels.path_deviation(1.0, 1.0, g) == pytest.approx(0.0)
    assert kernels.path_deviation(1.0, 5.0, g) == pytest.approx(4 / math.sqrt(2))
    assert kernels.path_deviation(10.0, 10.0, g) == pytest.approx(0.0, abs=1e-12)


def test_wrap_angle():
    for a in (-7.0, -math.pi, 0.0, 3.0, math.pi, 10.0):
        w = kernels.wrap_angle(a)
        assert -math.pi <= w < math.pi
        assert math.isclose(math.cos(w), math.cos(a), abs_tol=1e-12)
