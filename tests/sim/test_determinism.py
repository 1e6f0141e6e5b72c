import hashlib

import numba
import numpy as np

from navfail.sim import SimConfig, concatenate, simulate


def digest(ep) -> str:
    h = hashlib.sha256()
    for k, a in sorted(ep.arrays().items()):
        h.update(k.encode())
        h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()


CFG = SimConfig.from_dict({"n_episodes": 40})


def test_same_bytes_whatever_the_thread_count():
    before = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        one = digest(simulate(CFG, 7))
        numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
        many = digest(simulate(CFG, 7))
    finally:
        numba.set_num_threads(before)
    assert one == many


def test_same_bytes_whatever_the_chunking():
    whole = simulate(CFG, 7)
    parts = [simulate(CFG, 7, np.arange(a, b)) for a, b in ((0, 5), (5, 23), (23, 40))]
    assert digest(concatenate(parts)) == digest(whole)


def test_episode_depends_only_on_seed_and_index():
    a = simulate(CFG, 7, np.array([11]))
    b = simulate(CFG, 7, np.array([3, 11]))
    assert np.array_equal(a.x, b.x[b.episode_slice(1)])
    c = simulate(CFG, 8, np.array([11]))
    assert not (len(a.x) == len(c.x) and np.array_equal(a.x, c.x))


def test_seed_changes_the_data():
    assert digest(simulate(CFG, 1)) != digest(simulate(CFG, 2))


def test_simulating_leaves_torchs_thread_count_alone():
    """numba's OpenMP layer would set torch's thread count to NUMBA_NUM_THREADS at a
    process's first parallel kernel (a fresh process: that happens once)."""
    import subprocess
    import sys

    from tests.conftest import ROOT, child_env

    code = ("import torch; n = torch.get_num_threads(); assert n == 2, n; "
            "from navfail.sim import SimConfig, simulate; "
            "simulate(SimConfig.from_dict({'n_episodes': 4}), 7); "
            "print(torch.get_num_threads())")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       cwd=ROOT, timeout=300,
                       env=child_env(OMP_NUM_THREADS="2", MKL_NUM_THREADS="2",
                                     NUMBA_NUM_THREADS="1"))
    assert r.returncode == 0, r.stderr[-2000:]
    assert r.stdout.strip() == "2"


def test_both_parallel_entry_points_keep_torchs_threads(monkeypatch):
    import contextlib

    from navfail.sim import kernels
    from study.closed_loop.vector_env import VectorNavigation

    calls = []

    @contextlib.contextmanager
    def counted():
        calls.append(1)
        yield

    monkeypatch.setattr(kernels, "torch_threads_kept", counted)
    simulate(CFG, 7, np.arange(2))
    VectorNavigation(CFG, 7, np.arange(2)).reset()
    assert len(calls) == 2
