"""The shared-parameter network (torch): one for every robot of the team.

Actor: a small CNN over the pooled egocentric window (3 x 32 x 32 for the default 64-cell
window) -- three 3 x 3 convolutions of stride 2, 16/32/32 channels, ReLU --
flattened to 128 units, beside a 2-layer MLP (64 units) over the vector input (pose,
``agent_id``, teammates: :mod:`baselines.learned.features`); together through 128 units to
the action mean, ``tanh`` into ``[-1, 1]`` (forward, turn), and a state-independent log
standard deviation (a Gaussian for PPO; the mean is the deterministic action the shipped
policies take).  Critic (PPO only): the same trunk, its own weights, to one value.
About 0.2 M parameters in all (a checkpoint under 1 MB).

With ``coarse > 0`` the trunk has a third branch: the same three convolutions over the
``4 x coarse x coarse`` whole-map view (:mod:`baselines.learned.features`) to 64 units,
joined with the other two.  ``coarse = 0`` builds exactly the network above (same
parameter names), so the checkpoints trained before the view existed load unchanged.
"""

from __future__ import annotations

import torch
from torch import nn

__all__ = ["Trunk", "ActorCritic"]


def _convs(channels: int) -> nn.Sequential:
    return nn.Sequential(
        nn.Conv2d(channels, 16, 3, stride=2, padding=1), nn.ReLU(),
        nn.Conv2d(16, 32, 3, stride=2, padding=1), nn.ReLU(),
        nn.Conv2d(32, 32, 3, stride=2, padding=1), nn.ReLU(),
        nn.Flatten())


class Trunk(nn.Module):
    def __init__(self, side: int, vec_dim: int, hidden: int = 128, coarse: int = 0) -> None:
        super().__init__()
        self.cnn = _convs(3)
        with torch.no_grad():
            n_cnn = self.cnn(torch.zeros(1, 3, side, side)).shape[1]
        self.cnn_out = nn.Sequential(nn.Linear(n_cnn, hidden), nn.ReLU())
        self.mlp = nn.Sequential(nn.Linear(vec_dim, 64), nn.ReLU(), nn.Linear(64, 64), nn.ReLU())
        self.coarse = int(coarse)
        n_view = 0
        if self.coarse:
            self.view_cnn = _convs(4)
            with torch.no_grad():
                n = self.view_cnn(torch.zeros(1, 4, self.coarse, self.coarse)).shape[1]
            self.view_out = nn.Sequential(nn.Linear(n, 64), nn.ReLU())
            n_view = 64
        self.joint = nn.Sequential(nn.Linear(hidden + 64 + n_view, hidden), nn.ReLU())

    def forward(self, win: torch.Tensor, vec: torch.Tensor, view: torch.Tensor | None = None) -> torch.Tensor:
        parts = [self.cnn_out(self.cnn(win)), self.mlp(vec)]
        if self.coarse:
            if view is None:
                raise ValueError(f"this network reads a {self.coarse} x {self.coarse} whole-map view; none given")
            parts.append(self.view_out(self.view_cnn(view)))
        return self.joint(torch.cat(parts, dim=-1))


class ActorCritic(nn.Module):
    """``mean, log_std = model.actor(win, vec[, view])``; ``value = model.value(win, vec[, view])``."""

    def __init__(self, side: int, vec_dim: int, hidden: int = 128, log_std: float = -0.5,
                 coarse: int = 0) -> None:
        super().__init__()
        self.side, self.vec_dim, self.hidden, self.coarse = int(side), int(vec_dim), int(hidden), int(coarse)
        self.pi_trunk = Trunk(side, vec_dim, hidden, coarse)
        self.pi_head = nn.Linear(hidden, 2)
        self.log_std = nn.Parameter(torch.full((2,), float(log_std)))
        self.v_trunk = Trunk(side, vec_dim, hidden, coarse)
        self.v_head = nn.Linear(hidden, 1)
        with torch.no_grad():
            self.pi_head.weight.mul_(0.1)
            self.pi_head.bias.zero_()

    def actor(self, win, vec, view=None):
        mean = torch.tanh(self.pi_head(self.pi_trunk(win, vec, view)))
        return mean, self.log_std.expand_as(mean)

    def value(self, win, vec, view=None):
        return self.v_head(self.v_trunk(win, vec, view)).squeeze(-1)

    def actor_parameters(self):
        return list(self.pi_trunk.parameters()) + list(self.pi_head.parameters())
