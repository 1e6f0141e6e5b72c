"""A torch ``Dataset`` of windows whose batches are tensor slices.

Indexing with a list or tensor of indices returns a whole batch as a dict of
tensors; :func:`batch_loader` wraps it in a ``DataLoader`` over a
``BatchSampler``, so no batch is assembled sample by sample in Python.

>>> import torch
>>> ds = WindowDataset(features=torch.zeros(10, 3), target=torch.arange(10) % 2)
>>> batch = next(iter(batch_loader(ds, batch_size=4)))
>>> batch["features"].shape, batch["target"].tolist()
(torch.Size([4, 3]), [0, 1, 0, 1])
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import torch
from torch import Tensor
from torch.utils.data import DataLoader, Dataset, Sampler

from navfail.checks import ConfigError


class WindowDataset(Dataset):
    """Named tensors of equal length: ``features``, ``raw``, ``target``, ``cost``, ..."""

    def __init__(self, **tensors: Tensor) -> None:
        if not tensors:
            raise ConfigError("tensors: need at least one named tensor")
        n = {k: len(v) for k, v in tensors.items()}
        if len(set(n.values())) != 1:
            raise ConfigError(f"tensors: lengths differ {n}")
        self.tensors = {k: torch.as_tensor(v) for k, v in tensors.items()}
        self._n = next(iter(n.values()))

    def __len__(self) -> int:
        return self._n

    def __getitem__(self, idx: int | Sequence[int] | Tensor) -> dict[str, Tensor]:
        if not isinstance(idx, int):
            idx = torch.as_tensor(idx, dtype=torch.long)
        return {k: v[idx] for k, v in self.tensors.items()}


class TensorBatchSampler(Sampler[Tensor]):
    """Yields index tensors of ``batch_size`` (a seeded permutation per epoch if shuffled)."""

    def __init__(self, n: int, batch_size: int, shuffle: bool = False, seed: int = 0) -> None:
        self.n = n
        self.batch_size = batch_size
        self.shuffle = shuffle
        self.generator = torch.Generator().manual_seed(seed)

    def __len__(self) -> int:
        return (self.n + self.batch_size - 1) // self.batch_size

    def __iter__(self):
        order = (torch.randperm(self.n, generator=self.generator) if self.shuffle
                 else torch.arange(self.n))
        yield from order.split(self.batch_size)


def batch_loader(ds: WindowDataset, batch_size: int, shuffle: bool = False,
                 seed: int = 0, num_workers: int = 0) -> DataLoader:
    """A ``DataLoader`` that yields slices of ``ds`` (``shuffle`` uses a seeded generator)."""
    if batch_size < 1:
        raise ConfigError(f"batch_size: must be >= 1, got {batch_size}")
    return DataLoader(ds, batch_size=None,
                      sampler=TensorBatchSampler(len(ds), batch_size, shuffle, seed),
                      num_workers=num_workers)


#: Batch size of the Lightning models' training loaders unless a config sets one
#: (``configs/model/mlp.yaml``); ``None`` is one full batch (``configs/model/lr.yaml``).
DEFAULT_BATCH_SIZE = 1024


def train_loader(ds: WindowDataset, batch_size: int | None, seed: int = 0,
                 processes: int = 1) -> DataLoader:
    """Training batches: ``batch_size`` (``None``: all of ``ds``), shuffled by a seeded
    generator unless one batch holds everything. A distributed fit on ``processes``
    processes (each takes every ``processes``-th batch) gets batches of ``batch_size /
    processes``, so that one step of all processes sees ``batch_size`` samples and an
    epoch has as many steps as in one process."""
    bs = max(len(ds), 1) if batch_size is None else int(batch_size)
    shuffle = bs < len(ds)
    return batch_loader(ds, max(1, -(-bs // max(int(processes), 1))), shuffle=shuffle,
                        seed=seed)


def trainer_processes(dm: Any) -> int:
    """The processes of the fit a data module serves (Lightning's ``world_size``), 1 when
    no trainer holds it."""
    trainer = getattr(dm, "trainer", None)
    return int(getattr(trainer, "world_size", 1) or 1) if trainer is not None else 1


def eval_loader(ds: WindowDataset, batch_size: int | None, n_fit: int) -> DataLoader:
    """Validation, test or prediction batches: large (at least 8,192), in order."""
    bs = max(n_fit, 1) if batch_size is None else int(batch_size)
    return batch_loader(ds, max(bs, 8192))
