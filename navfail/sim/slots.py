"""Index layout of the flat parameter vectors and record channels the kernels share.

The compiled kernel takes plain float64 vectors (numba handles them best); these
names keep the kernel, the NumPy oracle and :mod:`navfail.sim.scenarios` in step.
"""

from __future__ import annotations

# Global parameter vector ``g`` (one per dataset).
G_ARENA = 0
G_START_X = 1
G_START_Y = 2
G_GOAL_X = 3
G_GOAL_Y = 4
G_DT = 5
G_MAX_STEPS = 6
G_GOAL_TOL = 7
G_V_MAX = 8
G_A_MAX = 9
G_OMEGA_MAX = 10
G_ALPHA_MAX = 11
G_MAX_RANGE = 12
G_K_ATT = 13
G_K_REP = 14
G_INFLUENCE = 15
G_K_HEADING = 16
G_CRUISE = 17
G_SLOW_DIST = 18
G_STOP_DIST = 19
G_BOUNDED = 20
G_REP_CAP = 21
G_CONTACT_DIST = 22
G_TERMINATE_ON_CONTACT = 23
G_DRIFT_NOISE = 24
G_RADIUS_MIN = 25
G_RADIUS_MAX = 26
G_KEEPOUT = 27
G_FRONT_HALF_ANGLE = 28
G_K_TAN = 29
G_WALLS = 30  # 1: walls are obstacles for the rays and for the clearance
G_CLEARANCE_SIGMA = 31
# hazard families (navfail.sim.scenarios.Hazards; all 0: off, today's world)
G_CROSSERS_MIN = 32  # F1 moving discs per episode
G_CROSSERS_MAX = 33
G_CROSSER_R_MIN = 34
G_CROSSER_R_MAX = 35
G_CROSSER_V_MIN = 36
G_CROSSER_V_MAX = 37
G_GLASS_SHARE = 38  # F2 share of a map's obstacles that are glass
G_GLASS_COS = 39  # cosine of the largest incidence angle glass still returns
G_CLEARANCE_RAYS = 40  # rays of the virtual scan the clearance comes from (glass on)
G_TRAPS = 41  # F4 trap templates on the start-goal line
G_GAP_MIN = 42
G_GAP_MAX = 43
G_DELAY_MIN = 44  # F3 command delay, ticks
G_DELAY_MAX = 45
G_TRACTION_MIN = 46  # F3 traction: a factor on the acceleration limits (1: off)
G_TRACTION_MAX = 47
G_ODO_HEADING = 48  # C2 odometry: heading random walk, rad / sqrt(s)
G_ODO_SCALE = 49  # C2 odometry: the size of the scale error (its sign per episode)
G_TRAP_POCKETS = 50  # F4: 1 templates may be U pockets, 0 gap pairs only
G_SIZE = 51

#: Commands in flight at most (F3), and the state a rollout carries: pose, velocities,
#: drift bias, then the pending commands (v, omega), oldest first.
MAX_DELAY = 8
S_SIZE = 6 + 2 * MAX_DELAY

# Columns of an obstacle row: centre, radius and kind.
O_X = 0
O_Y = 1
O_R = 2
O_KIND = 3  # K_SOLID, K_GLASS, or K_CROSSER + k for the episode's k-th moving disc
O_SIZE = 4
K_SOLID = 0.0
K_GLASS = 1.0
K_CROSSER = 2.0
#: Circles of one trap template at most (a U pocket), and templates per map.
TRAP_CIRCLES = 11
TRAPS_PER_MAP = 2

# Per-episode parameter rows ``p[e]``.
P_SIGMA = 0
P_DROPOUT = 1
P_DRIFT_RATE = 2
P_REP_SCALE = 3
P_SPEED_SCALE = 4
P_N_OBSTACLES = 5
P_SIZE = 6

# Per-step scalar record channels ``rec[e, t, c]``.
R_X = 0
R_Y = 1
R_THETA = 2
R_V = 3
R_OMEGA = 4
R_V_CMD = 5
R_OMEGA_CMD = 6
R_MIN_DIST = 7
R_PATH_DEV = 8
R_DIST_GOAL = 9
R_CLEARANCE = 10  # noisy clearance (what a 360-degree scan or a costmap reports)
R_VISIBLE = 11  # noise-free nearest obstacle along the beams (what the rays can see)
R_SIZE = 12

RECORD_NAMES = (
    "x", "y", "theta", "v", "omega", "v_cmd", "omega_cmd",
    "min_distance", "path_deviation", "distance_to_goal", "clearance", "visible_distance",
)
