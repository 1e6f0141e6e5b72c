"""Lightning models trained with per-sample weighted binary cross-entropy.

:class:`LitClassifier` is the LightningModule (logistic regression, MLP or
1D-conv, see :mod:`navfail.models.networks`); :class:`LightningEstimator` wraps
it in the :class:`~navfail.models.base.Estimator` interface. The loss of a
batch is ``mean_i(w_i * bce_i)`` with ``w`` from :mod:`navfail.weighting` (unit
mean over the fit partition); nothing is oversampled.

>>> import numpy as np
>>> rng = np.random.default_rng(0)
>>> X = rng.normal(size=(400, 3)).astype(np.float32)
>>> y = (X[:, 0] > 0).astype(np.int64)
>>> opt = functools.partial(torch.optim.LBFGS, line_search_fn="strong_wolfe")
>>> est = LightningEstimator("lr", optimizer=opt, max_epochs=10, batch_size=None,
...                          trainer={"enable_progress_bar": False})
>>> accuracy = ((est.fit(X, y).predict_proba(X)[:, 1] > 0.5) == y).mean()
>>> bool(accuracy > 0.95)
True
"""

from __future__ import annotations

import functools
import logging
import math
import warnings
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar

import lightning as L
import numpy as np
import torch
import torch.nn.functional as F
from lightning.fabric.utilities.exceptions import MisconfigurationException
from lightning.pytorch.callbacks import Callback, EarlyStopping, ModelCheckpoint
from lightning.pytorch.utilities.exceptions import SIGTERMException
from scipy.special import expit
from sklearn.base import BaseEstimator, ClassifierMixin
from sklearn.utils.validation import check_is_fitted
from torch import Tensor

from navfail.checks import (
    ConfigError,
    Interrupted,
    check_bool,
    check_choice,
    check_int,
    check_number,
    check_threshold,
)
from navfail.data.datasets import WindowDataset, eval_loader, train_loader, trainer_processes
from navfail.files import atomic_write
from navfail.metrics import (
    CostDetectionRate,
    CostWeightedF1,
    FalsePositiveRate,
    HighSeverityRecall,
)
from navfail.metrics.classes import AUROC
from navfail.metrics.functional import HIGH_SEVERITY_COST
from navfail.models.base import NavfailClassifier
from navfail.models.networks import ARCHS, build_net

if TYPE_CHECKING:
    from navfail.data.datamodules import NavDataModule

OptimizerFactory = Callable[..., torch.optim.Optimizer]


class LitClassifier(L.LightningModule):
    """A binary failure predictor; ``arch`` picks the network."""

    def __init__(self, arch: str = "mlp", n_features: int = 21, n_channels: int = 10,
                 net: dict[str, Any] | None = None, optimizer: OptimizerFactory | None = None,
                 l2: float = 0.0, threshold: float = 0.5, navfail: dict | None = None,
                 high_severity_cost: float = HIGH_SEVERITY_COST) -> None:
        super().__init__()
        if arch not in ARCHS:
            raise ConfigError(f"model.arch: unknown {arch!r}; allowed: {', '.join(ARCHS)}")
        self.save_hyperparameters(ignore=["optimizer"])
        self.net = build_net(arch, n_features=n_features, n_channels=n_channels, **(net or {}))
        self.input_key = "raw" if arch == "conv1d" else "features"
        self.optimizer_factory = optimizer or functools.partial(torch.optim.Adam, lr=1e-3)
        self.l2 = float(l2)
        self.stage_metrics = torch.nn.ModuleDict({stage: torch.nn.ModuleDict({
            "hsr": HighSeverityRecall(threshold=threshold, min_cost=high_severity_cost),
            "cdr": CostDetectionRate(threshold=threshold),
            "cw_f1": CostWeightedF1(threshold=threshold),
            "fpr": FalsePositiveRate(threshold=threshold),
            "auroc": AUROC()}) for stage in ("val", "test")})
        self._lbfgs_iters = 0

    def forward(self, x: Tensor) -> Tensor:
        return self.net(x)

    def _loss(self, batch: dict[str, Tensor]) -> tuple[Tensor, Tensor]:
        logits = self(batch[self.input_key])
        bce = F.binary_cross_entropy_with_logits(logits, batch["target"], reduction="none")
        loss = (bce * batch["weight"]).mean()
        if self.l2 > 0:
            penalty = sum((p**2).sum() for n, p in self.net.named_parameters()
                          if n.endswith("weight"))
            loss = loss + self.l2 * penalty
        return loss, logits

    def on_train_epoch_start(self) -> None:
        self._epoch_loss = torch.zeros((), dtype=torch.float64)
        self._epoch_n = 0

    def training_step(self, batch: dict[str, Tensor], batch_idx: int) -> Tensor:
        loss, _ = self._loss(batch)
        # accumulate here and log once per epoch: per-step logging costs more than a
        # small network's step on the CPU
        n = len(batch["target"])
        self._epoch_loss += loss.detach().double() * n
        self._epoch_n += n
        return loss

    @classmethod
    def for_data(cls, dm: NavDataModule, arch: str = "mlp", **kwargs: Any) -> LitClassifier:
        """A classifier sized for ``dm``'s table (its feature count and raw channels)."""
        t = dm.table
        return cls(arch, n_features=t.features.shape[1], n_channels=t.raw.shape[2],
                   **({"high_severity_cost": t.levels.high_severity} | kwargs))

    def _evaluate(self, batch: dict[str, Tensor], stage: str) -> None:
        loss, logits = self._loss(batch)
        p = torch.sigmoid(logits)
        y = batch["target"].to(torch.int64)
        c = batch["cost"]
        n = len(y)
        # synchronised over the processes of a distributed fit (early stopping reads it);
        # nothing to do in one process
        self.log(f"{stage}/loss", loss, on_epoch=True, prog_bar=stage == "val", batch_size=n,
                 sync_dist=True)
        for name, m in self.stage_metrics[stage].items():
            if name == "auroc":
                m.update(p, y)
            else:
                m.update(p, y, c)
            self.log(f"{stage}/{name}", m, on_epoch=True, batch_size=n)

    def validation_step(self, batch: dict[str, Tensor], batch_idx: int) -> None:
        self._evaluate(batch, "val")

    def test_step(self, batch: dict[str, Tensor], batch_idx: int) -> None:
        """``trainer.test(model, datamodule=dm)``: the same metrics on the test fold."""
        self._evaluate(batch, "test")

    def predict_step(self, batch: dict[str, Tensor], batch_idx: int) -> Tensor:
        """``trainer.predict(model, datamodule=dm)``: failure probabilities."""
        return torch.sigmoid(self(batch[self.input_key]))

    def configure_optimizers(self) -> torch.optim.Optimizer:
        return self.optimizer_factory(self.parameters())

    def on_train_epoch_end(self) -> None:
        if self._epoch_n:
            self.log("train/loss", (self._epoch_loss / self._epoch_n).float())
        opt = self.optimizers()
        opt = getattr(opt, "optimizer", opt)
        if isinstance(opt, torch.optim.LBFGS):
            state = opt.state[next(iter(self.parameters()))]
            done = int(state.get("n_iter", 0))
            made = done - self._lbfgs_iters
            self._lbfgs_iters = done
            # LBFGS returned before its iteration budget: converged (gradient or change tol)
            if made < opt.defaults["max_iter"]:
                self.trainer.should_stop = True

    def on_save_checkpoint(self, checkpoint: dict[str, Any]) -> None:
        checkpoint["navfail"] = self.hparams.get("navfail") or {}


class BestStateKeeper(L.Callback):
    """Keep a copy of the weights at the lowest ``val/loss`` in memory.

    The best epoch is restored at the end of ``fit`` (in every process of a distributed
    fit, so that the weights a spawned fit hands back are the best epoch's) whether or
    not checkpoints are written to disk.
    """

    def __init__(self, monitor: str = "val/loss") -> None:
        self.monitor = monitor
        self.best: float = math.inf
        self.state: dict[str, Tensor] | None = None

    def on_validation_end(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        if trainer.sanity_checking:
            return
        v = trainer.callback_metrics.get(self.monitor)
        if v is not None and float(v) < self.best:
            self.best = float(v)
            self.state = {k: t.detach().clone() for k, t in pl_module.state_dict().items()}

    def on_fit_end(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        if self.state is not None:
            pl_module.load_state_dict(self.state)


class SaveOnSigterm(Callback):
    """Save the training state (atomically) when Lightning stops the fit on SIGTERM.

    Not Lightning's ``OnExceptionCheckpoint``: with that callback present, ``fit`` reads
    ``ckpt_path=None`` as "last" and would resume a fresh run from an old interrupted
    checkpoint left in the same folder."""

    def __init__(self, path: Path) -> None:
        self.path = Path(path)

    def on_exception(self, trainer: L.Trainer, pl_module: L.LightningModule,
                     exception: BaseException) -> None:
        if isinstance(exception, SIGTERMException):
            atomic_write(self.path, lambda tmp: trainer.save_checkpoint(str(tmp)))


class ArrayDataModule(L.LightningDataModule):
    """Fit and validation datasets of arrays, served as a
    :class:`~navfail.data.datamodules.NavDataModule` serves its partitions."""

    def __init__(self, fit: WindowDataset, val: WindowDataset | None,
                 batch_size: int | None, seed: int = 0) -> None:
        super().__init__()
        self._datasets = {"fit": fit, "val": val if val is not None else WindowDataset(
            target=torch.zeros(0))}
        self.batch_size = batch_size
        self.seed = seed

    def dataset(self, name: str) -> WindowDataset:
        return self._datasets[name]

    def train_dataloader(self) -> Any:
        return train_loader(self._datasets["fit"], self.batch_size, self.seed,
                            trainer_processes(self))

    def val_dataloader(self) -> Any:
        return eval_loader(self._datasets["val"], self.batch_size, len(self._datasets["fit"]))


def _try_named(name: str, settings: Any, build: Callable[[Any], Any]) -> None:
    """``build(settings)``; a library's refusal becomes a :class:`ConfigError` naming the
    setting at fault (found by trying each of ``settings``' keywords alone)."""
    errors = (ValueError, TypeError, RuntimeError, MisconfigurationException)
    try:
        build(settings)
        return
    except errors as e:
        first = str(e).splitlines()[0] if str(e) else type(e).__name__
    if isinstance(settings, functools.partial):
        keywords, alone = settings.keywords, (
            lambda k: functools.partial(settings.func, **{k: settings.keywords[k]}))
    else:
        keywords, alone = settings, (lambda k: {k: settings[k]})
    for k in keywords:
        try:
            build(alone(k))
        except errors:
            raise ConfigError(f"{name}.{k}: {keywords[k]!r} refused: {first}") from None
    raise ConfigError(f"{name}: refused: {first}")


class LightningEstimator(NavfailClassifier, ClassifierMixin, BaseEstimator):
    """:class:`LitClassifier` behind scikit-learn's ``fit`` / ``predict_proba``.

    A scikit-learn estimator: the constructor stores its arguments, :meth:`validate`
    (called by ``fit`` and by the estimator factory, before any data) checks them, and
    :func:`sklearn.base.clone`, ``Pipeline`` and ``cross_validate`` work with it.

    >>> from sklearn.base import clone
    >>> clone(LightningEstimator(arch="lr", max_epochs=3)).get_params()["max_epochs"]
    3
    """

    def __init__(self, arch: str = "mlp", net: dict[str, Any] | None = None,
                 optimizer: OptimizerFactory | None = None, l2: float = 0.0,
                 max_epochs: int = 200, batch_size: int | None = 1024, patience: int = 15,
                 seed: int = 0, threshold: float = 0.5, C: float | None = None,
                 use_validation: bool = True, trainer: dict[str, Any] | None = None) -> None:
        self.arch = arch
        self.net = net
        self.optimizer = optimizer
        self.l2 = l2
        self.max_epochs = max_epochs
        self.batch_size = batch_size
        self.patience = patience
        self.seed = seed
        self.threshold = threshold
        self.C = C
        # whether the run holds validation episodes out (data.val_fraction of the training
        # episodes): the spec reads it; the estimator validates on what it is given
        self.use_validation = use_validation
        self.trainer = trainer

    expected_failed_checks: ClassVar[dict[str, str]] = {
        "check_sample_weight_equivalence_on_dense_data":
            "the loss is the mean of the weighted terms over a batch's rows, with an l2 "
            "penalty scaled by the number of rows (LR) and mini-batches that split a "
            "repeated row (MLP): a weight of 2 and a repeated row reach the same optimum "
            "only to the optimiser's tolerance, not to the check's"}

    @property
    def _allow_nd(self) -> bool:  # the 1D-conv reads raw windows (N, w, C)
        return self.arch == "conv1d"

    @property
    def input_kind(self) -> str:
        """What the network reads: standardised raw windows (1D-conv) or the features."""
        return "raw" if self.arch == "conv1d" else "features"

    @property
    def monitor_net(self) -> torch.nn.Module:
        """The trained network a monitor of this model holds."""
        return self.module_.net

    @property
    def trainer_kwargs(self) -> dict[str, Any]:
        return dict(self.trainer or {})

    def validate(self) -> LightningEstimator:
        """Check every setting, naming it; the network, optimizer and Trainer arguments
        are tried on a stand-in (also called by :meth:`fit`)."""
        check_choice("model.arch", self.arch, ARCHS)
        check_int("model.max_epochs", self.max_epochs, low=1)
        if self.batch_size is not None:
            check_int("model.batch_size", self.batch_size, low=1)
        check_int("model.patience", self.patience, low=0)
        check_number("model.l2", self.l2, 0.0)
        if self.C is not None:
            check_number("model.C", self.C, 0.0, open_low=True)
        check_bool("model.use_validation", self.use_validation)
        check_threshold(self.threshold)
        self._check_library_settings()
        return self

    def _check_library_settings(self) -> None:
        """What this estimator hands to torch and Lightning (network, optimizer, Trainer
        arguments), tried now on a stand-in, so that a bad value is refused before any data
        is built, by the setting's name, not with the library's traceback mid-fit."""
        try:
            net = build_net(self.arch, n_features=21, n_channels=10, **(self.net or {}))
        except TypeError as e:
            raise ConfigError(f"model.net: {e} (allowed: hidden, dropout for mlp; width, "
                              "kernel_size for conv1d)") from None
        if self.optimizer is not None:
            _try_named("model.optimizer", self.optimizer,
                       lambda f: f(list(net.parameters())))
        base = dict(max_epochs=1, logger=False, enable_checkpointing=False,
                    enable_model_summary=False, enable_progress_bar=False,
                    accelerator="cpu", devices=1)
        level = logging.getLogger("lightning.pytorch").level
        logging.getLogger("lightning.pytorch").setLevel(logging.WARNING)
        try:
            _try_named("trainer", self.trainer_kwargs,
                       lambda kw: L.Trainer(**(base | kw)))
        finally:
            logging.getLogger("lightning.pytorch").setLevel(level)

    def _dataset(self, X: np.ndarray, y: np.ndarray, w: np.ndarray | None,
                 cost: np.ndarray | None) -> WindowDataset:
        y = np.asarray(y)
        return WindowDataset(**{
            self.input_kind: torch.as_tensor(np.asarray(X, dtype=np.float32)),
            "target": torch.as_tensor(y.astype(np.float32)),
            "weight": torch.as_tensor(np.ones(len(y), np.float32) if w is None
                                      else np.asarray(w, dtype=np.float32)),
            "cost": torch.as_tensor(np.where(y > 0, 1.0, 0.0).astype(np.float32)
                                    if cost is None else np.asarray(cost, dtype=np.float32)),
        })

    def fit(self, X: np.ndarray, y: np.ndarray, sample_weight: np.ndarray | None = None, *,
            cost: np.ndarray | None = None,
            eval_set: Sequence[np.ndarray | None] | None = None, **kwargs: Any
            ) -> LightningEstimator:
        """Train on arrays; ``eval_set = (X_val, y_val, w_val, cost_val)`` enables early
        stopping. The arrays are served as :meth:`fit_datamodule` serves a data module's
        partitions (same batch size, shuffling and validation batches)."""
        self.validate()
        X, y, sample_weight = self._fit_inputs(X, y, sample_weight)
        X = X.astype(np.float32, copy=False)
        val = self._dataset(*eval_set) if eval_set is not None and len(eval_set[0]) else None
        dm = ArrayDataModule(self._dataset(X, y, sample_weight, cost), val,
                             self.batch_size, self.seed)
        n_features = X.shape[-1] if self.input_kind == "features" else 21
        n_channels = X.shape[-1] if self.input_kind == "raw" else 10
        classes = self.classes_
        out = self._fit(dm, n_features, n_channels, **kwargs)
        self.classes_ = classes  # the labels as given (LabelEncoder semantics)
        return out

    def fit_datamodule(self, dm: L.LightningDataModule, **kwargs: Any) -> LightningEstimator:
        """Train with ``trainer.fit(module, datamodule=dm)`` on a
        :class:`~navfail.data.datamodules.NavDataModule` (its loaders as they are; early
        stopping when it holds validation episodes out)."""
        self.validate()
        dm.setup("fit")
        t = dm.table
        out = self._fit(dm, t.features.shape[1], t.raw.shape[2],
                        high_severity_cost=t.levels.high_severity, **kwargs)
        # what scoring checks a later X against: the features' width, or the window's
        # length of raw windows (N, w, C)
        self.n_features_in_ = t.raw.shape[1] if self.input_kind == "raw" else \
            t.features.shape[1]
        return out

    def _fit(self, dm: L.LightningDataModule, n_features: int, n_channels: int, *,
             logger: Any = False, callbacks: list | None = None,
             checkpoint_dir: str | None = None, ckpt_path: str | None = None,
             navfail_meta: dict | None = None,
             high_severity_cost: float = HIGH_SEVERITY_COST, **_: Any) -> LightningEstimator:
        # the settings are validated by fit / fit_datamodule, before any data is read
        self.best_checkpoint_: str | None = None
        L.seed_everything(self.seed, workers=True, verbose=False)
        n_fit = len(dm.dataset("fit"))
        l2 = self.l2 if self.C is None else sklearn_equivalent_l2(n_fit, self.C)
        module = LitClassifier(self.arch, n_features=n_features, n_channels=n_channels,
                               net=dict(self.net or {}), optimizer=self.optimizer, l2=l2,
                               threshold=self.threshold, navfail=navfail_meta,
                               high_severity_cost=high_severity_cost)
        cbs = list(callbacks or [])
        ckpt_cb = None
        keeper = None
        has_val = len(dm.dataset("val")) > 0
        if has_val:
            if self.patience:
                cbs.append(EarlyStopping(monitor="val/loss", patience=self.patience,
                                         mode="min"))
            keeper = BestStateKeeper("val/loss")
            cbs.append(keeper)
        if checkpoint_dir:
            # with validation: the lowest val/loss; without (LR): the converged last epoch
            ckpt_cb = ModelCheckpoint(dirpath=checkpoint_dir, filename="best",
                                      monitor="val/loss" if has_val else None, mode="min",
                                      save_last=True, enable_version_counter=False)
            cbs.append(ckpt_cb)
            # a SIGTERM (a scheduler's pre-emption) saves the state reached, to resume from
            cbs.append(SaveOnSigterm(Path(checkpoint_dir) / "interrupted.ckpt"))
        # no progress bar unless the trainer settings ask for one (a scikit-learn user's
        # fit prints nothing; scripts/train.py sets it from the terminal)
        kw = dict(max_epochs=self.max_epochs, logger=logger, callbacks=cbs,
                  enable_progress_bar=False,
                  enable_checkpointing=ckpt_cb is not None, enable_model_summary=False,
                  num_sanity_val_steps=0, deterministic=True, accelerator="cpu",
                  devices=1, log_every_n_steps=1, limit_val_batches=1.0 if has_val else 0)
        kw.update(self.trainer_kwargs)
        lightning_log = logging.getLogger("lightning.pytorch")
        level = lightning_log.level
        lightning_log.setLevel(logging.WARNING)
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message=".*LeafSpec.*")
            warnings.filterwarnings("ignore", message=".*does not have many workers.*")
            trainer = L.Trainer(**kw)
            try:
                trainer.fit(module, datamodule=dm, ckpt_path=ckpt_path)
            except SIGTERMException:  # Lightning's is a SystemExit with status 0
                saved = Path(checkpoint_dir or ".") / "interrupted.ckpt"
                ok = bool(checkpoint_dir) and saved.exists()
                raise Interrupted(f"SIGTERM during epoch {trainer.current_epoch}; "
                                  + (f"state saved to {saved}" if ok
                                     else "no checkpoint was written"),
                                  checkpoint=str(saved) if ok else None) from None
            finally:
                lightning_log.setLevel(level)
        if ckpt_cb is not None and ckpt_cb.best_model_path:
            self.best_checkpoint_ = ckpt_cb.best_model_path
        # the trainer refers to the module and the data module and they to it: keep neither
        # link, so the trained module does not hold the trainer (and its data) alive
        module.trainer = None
        dm.trainer = None
        self.module_ = module.eval()
        self.classes_ = np.array([0, 1])
        return self

    def predict_proba(self, X: Any) -> np.ndarray:
        """Two columns of probabilities; a float32 tensor (the training loop's test
        partition) is checked as an array is, without a copy."""
        if isinstance(X, Tensor):
            X = X.numpy()
        return super().predict_proba(X)

    def decision_function(self, X: np.ndarray | Tensor) -> np.ndarray:
        """Logits of ``X``: an array (checked as at fit) or a float32 tensor (the
        training loop's own partitions, read as they are)."""
        if isinstance(X, Tensor):
            check_is_fitted(self)
            return self._logits(X)
        X = self._predict_input(X)
        return self._logits(torch.from_numpy(np.ascontiguousarray(X, dtype=np.float32)))

    def _logits(self, X: Tensor, chunk: int = 65_536) -> np.ndarray:
        out = []
        with torch.inference_mode():
            for a in range(0, len(X), chunk):
                out.append(self.module_(X[a:a + chunk]).double().numpy())
        return np.concatenate(out) if out else np.zeros(0)

    def positive_proba(self, X: np.ndarray | Tensor) -> np.ndarray:
        """Failure probabilities of checked ``X`` (:meth:`predict_proba` checks it)."""
        if not isinstance(X, Tensor):
            X = torch.from_numpy(np.ascontiguousarray(X, dtype=np.float32))
        return expit(self._logits(X))


def sklearn_equivalent_l2(n_train: int, C: float = 1.0) -> float:
    """The ``l2`` that makes the mean loss match scikit-learn's ``LogisticRegression(C)``.

    scikit-learn minimises ``0.5 ||w||^2 + C sum_i w_i loss_i``; dividing by ``C N``
    gives ``mean_i w_i loss_i + ||w||^2 / (2 C N)``.
    """
    if n_train <= 0 or not (C > 0 and math.isfinite(C)):
        raise ConfigError(f"C: must be > 0 with a non-empty training set, got C={C}, "
                         f"n={n_train}")
    return 1.0 / (2.0 * C * n_train)
