"""Training beyond one process: Lightning's DDP on 2 CPU processes (gloo)."""

from __future__ import annotations

import os

import numpy as np
import pytest
import torch
import torch.distributed as dist
import torch.multiprocessing as mp

from navfail.metrics import CostDetectionRate, CostWeightedF1, HighSeverityRecall


def _rank(rank: int, port: int, p, y, c, out) -> None:
    os.environ.update(MASTER_ADDR="127.0.0.1", MASTER_PORT=str(port))
    dist.init_process_group("gloo", rank=rank, world_size=2)
    try:
        half = slice(rank, None, 2)  # each process sees every other sample
        for name, m in (("hsr", HighSeverityRecall()), ("cdr", CostDetectionRate()),
                        ("cw_f1", CostWeightedF1())):
            m.update(p[half], y[half], c[half])
            out[f"{name}_{rank}"] = float(m.compute())
    finally:
        dist.destroy_process_group()


@pytest.mark.slow  # in .ci/run (make test-all), not make test
def test_safety_metrics_are_summed_over_the_processes_of_a_distributed_run():
    g = torch.Generator().manual_seed(0)
    n = 2000
    y = (torch.rand(n, generator=g) < 0.3).long()
    c = torch.where(y > 0, torch.tensor([1.0, 5.0, 25.0])[torch.randint(0, 3, (n,),
                                                                        generator=g)], 0.0)
    p = torch.rand(n, generator=g)
    with mp.Manager() as manager:
        out = manager.dict()
        port = 29500 + os.getpid() % 1000
        mp.start_processes(_rank, args=(port, p, y, c, out), nprocs=2, start_method="spawn")
        got = dict(out)
    for name, m in (("hsr", HighSeverityRecall()), ("cdr", CostDetectionRate()),
                    ("cw_f1", CostWeightedF1())):
        m.update(p, y, c)
        whole = float(m.compute())
        # both processes report the metric of all samples, not of their half
        assert got[f"{name}_0"] == pytest.approx(whole, abs=1e-12)
        assert got[f"{name}_1"] == pytest.approx(whole, abs=1e-12)


@pytest.mark.slow
def test_ddp_cpu_fold_metrics_match_one_process(tmp_path):
    """``trainer=ddp_cpu`` (2 processes) against one process, the same MLP fold."""
    from hydra import compose, initialize_config_dir
    from omegaconf import OmegaConf

    from navfail.cli import configs_dir, data_config
    from navfail.data.load import load_table
    from navfail.training.spec import RunSpec

    d = data_config("sim") | {"n_episodes": 300}
    table = load_table(d, 0, tmp_path)
    with initialize_config_dir(str(configs_dir()), version_base="1.3"):
        model = OmegaConf.to_container(compose("model/mlp")["model"], resolve=True)
        ddp = OmegaConf.to_container(compose("trainer/ddp_cpu")["trainer"], resolve=True)
    model |= {"max_epochs": 8, "patience": 3}
    spec = RunSpec.build(data="sim", table=table, model="mlp", model_cfg=model,
                         scheme="fixed", params={"lam": 2.0}, n_folds=3)
    one = spec.run_fold(table, 0).metrics
    two = spec.run_fold(table, 0, spec.estimator_factory(ddp)).metrics
    for k, tol in (("auroc", 0.01), ("hsr", 0.05), ("fpr", 0.05), ("cw_f1", 0.05)):
        assert abs(one[k] - two[k]) <= tol, (k, one[k], two[k])
    assert np.isfinite(two["auroc"])
