"""The torch networks behind the Lightning models: logistic regression, MLP, 1D-conv."""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import Tensor, nn

from navfail.checks import ConfigError, check_int, check_list, check_number

ARCHS = ("lr", "mlp", "conv1d")


class LogisticNet(nn.Module):
    """One linear layer on the standardised features -> a logit."""

    def __init__(self, n_inputs: int) -> None:
        super().__init__()
        #: What the network is, for code that runs it another way (the streaming
        #: monitor's NumPy path); an attribute, so it survives TorchScript and export.
        self.kind = "lr"
        self.linear = nn.Linear(n_inputs, 1)

    def forward(self, x: Tensor) -> Tensor:
        return self.linear(x).squeeze(-1)


class MLPNet(nn.Module):
    """Fully connected ReLU layers (paper: 128-64-32) -> a logit."""

    def __init__(self, n_inputs: int, hidden: Sequence[int] = (128, 64, 32),
                 dropout: float = 0.0) -> None:
        super().__init__()
        self.kind = "mlp"
        layers: list[nn.Module] = []
        prev = n_inputs
        for h in hidden:
            layers += [nn.Linear(prev, int(h)), nn.ReLU()]
            if dropout > 0:
                layers.append(nn.Dropout(dropout))
            prev = int(h)
        layers.append(nn.Linear(prev, 1))
        self.layers = nn.Sequential(*layers)

    def forward(self, x: Tensor) -> Tensor:
        return self.layers(x).squeeze(-1)


class Conv1DNet(nn.Module):
    """A small temporal convolutional network over raw windows ``(B, w, C)``.

    Two dilated causal-style convolutions over time, then the mean over time and
    the last step's activations concatenated, then a linear head.
    """

    def __init__(self, n_channels: int, width: int = 32, kernel_size: int = 3) -> None:
        super().__init__()
        self.kind = "conv1d"
        self.conv1 = nn.Conv1d(n_channels, width, kernel_size, padding=kernel_size - 1)
        self.conv2 = nn.Conv1d(width, width, kernel_size, dilation=2,
                               padding=2 * (kernel_size - 1))
        self.head = nn.Sequential(nn.Linear(2 * width, width), nn.ReLU(), nn.Linear(width, 1))

    def forward(self, x: Tensor) -> Tensor:
        w = x.shape[1]
        h = torch.relu(self.conv1(x.transpose(1, 2)))[:, :, :w]
        h = torch.relu(self.conv2(h))[:, :, :w]
        z = torch.cat([h.mean(dim=2), h[:, :, -1]], dim=1)
        return self.head(z).squeeze(-1)


def build_net(arch: str, *, n_features: int, n_channels: int, hidden: Sequence[int] = (128, 64, 32),
              dropout: float = 0.0, width: int = 32, kernel_size: int = 3) -> nn.Module:
    """The network for ``arch`` (``lr``, ``mlp`` or ``conv1d``); its settings are checked
    (``model.net.*``)."""
    hidden = [check_int("model.net.hidden", h, low=1)
              for h in check_list("model.net.hidden", hidden)]
    check_number("model.net.dropout", dropout, 0.0, 1.0, open_high=True)
    check_int("model.net.width", width, low=1)
    check_int("model.net.kernel_size", kernel_size, low=1)
    if arch == "lr":
        return LogisticNet(n_features)
    if arch == "mlp":
        return MLPNet(n_features, hidden, dropout)
    if arch == "conv1d":
        return Conv1DNet(n_channels, width, kernel_size)
    raise ConfigError(f"model.arch: unknown {arch!r}; allowed: {', '.join(ARCHS)}")
