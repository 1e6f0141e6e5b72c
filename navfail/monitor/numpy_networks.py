"""The project's networks as float64 NumPy functions of one input, for streaming.

At batch 1 a TorchScript call costs mostly interpreter overhead; a few NumPy products
of the network's own weights cost a few microseconds. :func:`numpy_network` builds
them for the ``lr``, ``mlp`` and ``conv1d`` networks (matched by their ``kind``), with
the monitor's input scaler folded in.

Speed twin of the TorchScript networks at batch 1, kept for what it buys streaming:
``python -m benchmarks monitor`` (with the incremental features, ``StreamingMonitor.push``
is 4.7-8.5x faster than the module's whole-window ``push``).
"""

from __future__ import annotations

from collections.abc import Callable
from functools import partial

import numpy as np
from torch import Tensor, nn

Layer = tuple[np.ndarray, np.ndarray] | None


def numpy_network(net: nn.Module, scale: Tensor, shift: Tensor,
                  window: int) -> Callable[[list], float] | None:
    """The monitor's network, with its input scaler folded in, as a float64 NumPy
    function of one input (the 21 features for ``lr`` and ``mlp``, the buffered raw
    rows for ``conv1d``) returning the logit; ``None`` for any other network (one
    without navfail's ``kind``, e.g. from a monitor exported before networks carried it:
    the caller then runs the network itself).

    At batch 1 a TorchScript call costs mostly interpreter overhead (about 15 us for
    the 128-64-32 MLP, 90 us for the 1D-conv network); a few NumPy products cost a
    few. The weights are the network's own; dropout is the identity in a monitor
    (evaluation mode). Tested against the network on every window of a stream.
    """
    kind = getattr(net, "kind", None)  # navfail's networks say what they are
    s, t = _f64(scale), _f64(shift)
    if kind in ("lr", "mlp"):
        chain = _chain([net.linear] if kind == "lr" else list(net.layers.children()))
        if chain is None or chain[0] is None:
            return None
        w, b = chain[0]
        # (x * s + t) @ W + b = x @ (s[:, None] * W) + (t @ W + b)
        chain[0] = (s[:, None] * w, t @ w + b)
        return partial(_run_chain, chain)
    if kind == "conv1d":
        head = _chain(list(net.head.children()))
        convs = [_conv(net.conv1), _conv(net.conv2)]
        if head is None or None in convs:
            return None
        return _ConvRunner(convs, head, s, t, window)
    return None


def _f64(x: Tensor) -> np.ndarray:
    return x.detach().double().numpy().copy()


def _chain(mods: list[nn.Module]) -> list[Layer] | None:
    """Linear and ReLU (and identity Dropout) layers as ``(W, b)`` / ``None``."""
    chain: list[Layer] = []
    for m in mods:
        kind = getattr(m, "original_name", type(m).__name__)
        if kind == "Linear":
            chain.append((_f64(m.weight).T.copy(), _f64(m.bias)))
        elif kind == "ReLU":
            chain.append(None)
        elif kind != "Dropout":
            return None
    return chain or None


def _conv(m: nn.Module) -> tuple[np.ndarray, np.ndarray, int] | None:
    """A causal ``Conv1d`` (padding ``(k - 1) * dilation``, stride 1, one group, output
    cut to the input length) as ``(W (k * C_in, C_out), b, dilation)``."""
    w = _f64(m.weight)  # (out, in, k)
    k, dil = w.shape[2], int(m.dilation[0])
    if (int(m.stride[0]), int(m.groups), int(m.padding[0])) != (1, 1, (k - 1) * dil):
        return None
    return w.transpose(2, 1, 0).reshape(k * w.shape[1], w.shape[0]), _f64(m.bias), dil


def _run_chain(chain: list[Layer], x: list[float] | np.ndarray) -> float:
    h = np.asarray(x, dtype=np.float64)
    for layer in chain:
        if layer is None:
            np.maximum(h, 0.0, out=h)
        else:
            h = h @ layer[0] + layer[1]
    return float(h[..., 0])


class _ConvRunner:
    """The 1D-conv network on one window, with preallocated, zero-padded buffers that
    the causal convolutions read through fixed strided views (im2col without
    per-call padding). One instance per streaming monitor; not thread-safe."""

    def __init__(self, convs: list, head: list[Layer], scale: np.ndarray,
                 shift: np.ndarray, window: int) -> None:
        self.scale, self.shift, self.w = scale, shift, window
        self.layers = []  # per layer: (im2col view, weight, bias, output buffer)
        c = scale.shape[0]
        pad = np.zeros(((convs[0][0].shape[0] // c - 1) * convs[0][2] + window, c))
        self.x = pad[-window:]
        for i, (weight, bias, dil) in enumerate(convs):
            k = weight.shape[0] // c
            # row t of the im2col matrix is pad[t], pad[t + dil], ..., pad[t + (k-1) dil]
            view = np.lib.stride_tricks.as_strided(
                pad, shape=(window, k, c), writeable=False,
                strides=(pad.strides[0], dil * pad.strides[0], pad.strides[1]))
            c = weight.shape[1]
            if i + 1 < len(convs):
                nxt = convs[i + 1]
                pad = np.zeros(((nxt[0].shape[0] // c - 1) * nxt[2] + window, c))
                out = pad[-window:]
            else:
                out = np.zeros((window, c))
            self.layers.append((view.reshape(window, -1) if dil == 1 else view, weight, bias,
                                out))
        self.h = out
        self.z = np.zeros(2 * c)
        # the head reads [mean over time | last step]: the mean's 1/w goes into its weights
        w0, b0 = head[0]
        w0 = w0.copy()
        w0[:c] /= window
        self.head = [(w0, b0), *head[1:]]

    def __call__(self, rows: np.ndarray | list) -> float:
        np.multiply(rows, self.scale, out=self.x)
        self.x += self.shift
        for cols, weight, bias, out in self.layers:
            np.matmul(cols.reshape(self.w, -1), weight, out=out)
            out += bias
            np.maximum(out, 0.0, out=out)
        c = self.h.shape[1]
        np.add.reduce(self.h, axis=0, out=self.z[:c])
        self.z[c:] = self.h[-1]
        return _run_chain(self.head, self.z)
