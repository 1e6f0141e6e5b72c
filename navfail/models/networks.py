"""The torch networks behind the models: logistic regression, MLP, 1D-conv (trained by
Lightning) and the hand rules (:class:`RuleNet`, nothing to train)."""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import Tensor, nn

from navfail.checks import ConfigError, check_int, check_list, check_number

#: The networks Lightning trains.
ARCHS = ("lr", "mlp", "conv1d")
#: Every network a monitor can hold: the trained ones and the hand rules.
MONITOR_ARCHS = (*ARCHS, "rule")
#: The hand rules: alert while the clearance is below a distance, while the time to
#: collision is below a time, while the path deviation is above a distance, or on any.
RULES = ("clearance", "clearance_window", "ttc", "deviation", "any")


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


class RuleNet(nn.Module):
    """A hand rule as a network of the standardised features.

    The features are unstandardised with the fold's scaler (buffers), and the logit is
    the margin by which the rule's quantity passes its limit, in units of ``scale_m``
    (distances) or ``scale_s`` (times); ``any`` takes the largest margin. So the
    probability is 0.5 exactly at the limit and monotone in the quantity: thresholds
    chosen at a false-alarm budget move the limit, as for a learned model's score.

    - ``clearance``: alert while the clearance (feature ``clearance_column``: the
      clearance channel, or the smallest range reading where the data has none) is
      below ``distance_m``;
    - ``clearance_window``: the same on the window's smallest clearance (memory, as a
      costmap keeps an obstacle it no longer sees);
    - ``ttc``: alert while the time to collision, ``(clearance - contact_m) / closing
      speed`` (closing speed: minus the clearance's trend over the window, feature
      ``trend_column``, in m/s), capped at ``ttc_cap_s``, is below ``ttc_s``;
    - ``deviation``: alert while the path deviation (``deviation_column``) is above
      ``deviation_m``.

    >>> net = RuleNet(3, "clearance", clearance_column=1, distance_m=0.8)
    >>> torch.sigmoid(net(torch.tensor([[0.0, 0.8, 0.0], [0.0, 0.3, 0.0]]))).tolist()
    [0.5, 0.7310585975646973]
    """

    def __init__(self, n_inputs: int, rule: str = "clearance", clearance_column: int = -1,
                 trend_column: int = -1, deviation_column: int = -1, distance_m: float = 0.8,
                 ttc_s: float = 2.0, deviation_m: float = 1.5, contact_m: float = 0.2,
                 ttc_cap_s: float = 10.0, scale_m: float = 0.5, scale_s: float = 1.0) -> None:
        super().__init__()
        if rule not in RULES:
            raise ConfigError(f"model.rule: unknown {rule!r}; allowed: {', '.join(RULES)}")
        self.kind = "rule"
        self.rule = rule
        self.use_clearance = rule in ("clearance", "clearance_window", "any")
        self.use_ttc = rule in ("ttc", "any")
        self.use_deviation = rule in ("deviation", "any")
        for name, col, used in (("clearance_column", clearance_column,
                                 self.use_clearance or self.use_ttc),
                                ("trend_column", trend_column, self.use_ttc),
                                ("deviation_column", deviation_column, self.use_deviation)):
            if used:
                check_int(f"model.net.{name}", col, low=0, high=n_inputs - 1)
        self.clearance_column = int(clearance_column)
        self.trend_column = int(trend_column)
        self.deviation_column = int(deviation_column)
        self.distance_m = check_number("model.distance_m", distance_m, 0.0)
        self.ttc_s = check_number("model.ttc_s", ttc_s, 0.0, open_low=True)
        self.deviation_m = check_number("model.deviation_m", deviation_m, 0.0)
        self.contact_m = check_number("model.contact_m", contact_m, 0.0)
        self.ttc_cap_s = check_number("model.ttc_cap_s", ttc_cap_s, self.ttc_s,
                                      open_low=True)
        self.scale_m = check_number("model.scale_m", scale_m, 0.0, open_low=True)
        self.scale_s = check_number("model.scale_s", scale_s, 0.0, open_low=True)
        self.register_buffer("feature_mean", torch.zeros(n_inputs))
        self.register_buffer("feature_std", torch.ones(n_inputs))

    def forward(self, x: Tensor) -> Tensor:
        q = x * self.feature_std + self.feature_mean
        margins: list[Tensor] = []
        if self.use_clearance:
            margins.append((self.distance_m - q[:, self.clearance_column]) / self.scale_m)
        if self.use_ttc:
            closing = (-q[:, self.trend_column]).clamp_min(1e-6)
            ttc = ((q[:, self.clearance_column] - self.contact_m) / closing).clamp(
                0.0, self.ttc_cap_s)
            margins.append((self.ttc_s - ttc) / self.scale_s)
        if self.use_deviation:
            margins.append((q[:, self.deviation_column] - self.deviation_m) / self.scale_m)
        return torch.stack(margins, dim=1).amax(dim=1)


def build_net(arch: str, *, n_features: int, n_channels: int, hidden: Sequence[int] = (128, 64, 32),
              dropout: float = 0.0, width: int = 32, kernel_size: int = 3,
              **rule: object) -> nn.Module:
    """The network for ``arch`` (``lr``, ``mlp``, ``conv1d`` or ``rule``, whose settings
    are :class:`RuleNet`'s); its settings are checked (``model.net.*``)."""
    if arch == "rule":
        return RuleNet(n_features, **rule)  # type: ignore[arg-type]
    if rule:
        raise ConfigError(f"model.net.{sorted(rule)[0]}: unknown setting of the {arch!r} "
                          "network")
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
    raise ConfigError(f"model.arch: unknown {arch!r}; allowed: {', '.join(MONITOR_ARCHS)}")
