"""The HPDL network: per-modality LSTM codes over the episode's decisions → attention fusion
(eq. 2) → F̃; π_H(F̃, s) an MLP over [F̃, s] → option logits (eq. 3), and a value head (the
policy-gradient baseline).

Why the LSTM runs over *decisions*: each option-level observation already summarises the option's
1 kHz / 100 Hz signals in time- and frequency-domain statistics (issue 3's extractor); what a
per-decision policy lacks is memory of what earlier options felt (a probe, a slipping grasp). The
LSTM carries that through the episode, and the recurrent state is the ``state`` of
:meth:`~tdhl.agents.tdhl.agent.TDHLAgent.predict`.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
import torch
from numpy.typing import NDArray
from torch import Tensor, nn

from tdhl.agents.tdhl.config import TDHLConfig
from tdhl.features.fusion import AttentionFusion, TemporalEncoder, split_modalities
from tdhl.features.modalities import MODALITIES

Hidden = dict[str, tuple[Tensor, Tensor]]


class RunningNorm:
    """Running mean / variance of an observation vector (parallel-update formula), used to
    scale inputs to O(1). ``frozen`` copies are what rollouts and one update use."""

    def __init__(self, dim: int, clip: float = 10.0) -> None:
        self.mean = np.zeros(dim)
        self.var = np.ones(dim)
        self.count = 1e-4
        self.clip = clip

    def update(self, x: NDArray[Any]) -> None:
        x = np.asarray(x, dtype=np.float64).reshape(-1, self.mean.size)
        if x.shape[0] == 0:
            return
        b_mean, b_var, n = x.mean(axis=0), x.var(axis=0), x.shape[0]
        delta = b_mean - self.mean
        total = self.count + n
        self.mean = self.mean + delta * n / total
        m2 = self.var * self.count + b_var * n + delta**2 * self.count * n / total
        self.var = m2 / total
        self.count = total

    def __call__(self, x: NDArray[Any]) -> NDArray[np.float32]:
        z = (np.asarray(x, dtype=np.float64) - self.mean) / np.sqrt(self.var + 1e-8)
        return np.clip(z, -self.clip, self.clip).astype(np.float32)

    def state_dict(self) -> dict[str, Any]:
        return {"mean": self.mean.tolist(), "var": self.var.tolist(), "count": self.count}

    def load_state_dict(self, data: Mapping[str, Any]) -> None:
        mean = np.asarray(data["mean"], dtype=np.float64)
        if mean.shape != self.mean.shape:
            raise ValueError(f"normaliser size {mean.size} != {self.mean.size}")
        self.mean = mean
        self.var = np.asarray(data["var"], dtype=np.float64)
        self.count = float(data["count"])


def _mlp(in_dim: int, hidden: tuple[int, ...], out_dim: int) -> nn.Sequential:
    layers: list[nn.Module] = []
    for h in hidden:
        layers += [nn.Linear(in_dim, h), nn.ReLU()]
        in_dim = h
    layers.append(nn.Linear(in_dim, out_dim))
    return nn.Sequential(*layers)


class HPDLNetwork(nn.Module):
    """Args:
    dims: tactile feature size per modality, in the env's ``obs["tactile"]`` layout.
    state_dim: size of s = [proprio (incl. phase), estimate].
    n_options: |𝓗|.
    config: sizes and the ``fusion`` switch (False: pressure only, α ≡ 1).
    """

    def __init__(
        self, dims: Mapping[str, int], state_dim: int, n_options: int, config: TDHLConfig
    ) -> None:
        super().__init__()
        self.dims = {m: int(dims.get(m, 0)) for m in MODALITIES}
        mods = tuple(m for m in MODALITIES if self.dims[m] > 0)
        if not config.fusion:
            if "pressure" not in mods:
                raise ValueError("fusion=False (w/o MF) needs pressure features in the obs")
            mods = ("pressure",)
        self.modalities = mods
        d = config.d_model
        self.encoders = nn.ModuleDict(
            {m: TemporalEncoder(self.dims[m], d, config.lstm_hidden) for m in mods}
        )
        self.fusion = AttentionFusion({m: d for m in mods}, d, single_modal=not config.fusion)
        self.actor = _mlp(d + state_dim, config.hidden, n_options)
        self.critic = _mlp(d + state_dim, (128, 64), 1)
        # Small last layer: a near-uniform initial π_H (every option gets tried).
        last = self.actor[-1]
        assert isinstance(last, nn.Linear)
        nn.init.uniform_(last.weight, -1e-3, 1e-3)
        nn.init.zeros_(last.bias)

    def feature_parameters(self) -> list[nn.Parameter]:
        """What Algorithm 1's feature-weight phase trains: the temporal encoders and the
        attention (W_i, w_i)."""
        return [*self.encoders.parameters(), *self.fusion.parameters()]

    def forward(
        self, tactile: Tensor, state: Tensor, hidden: Hidden | None = None
    ) -> tuple[Tensor, Tensor, Tensor, Hidden]:
        """``tactile (B, T, Σdims)``, ``state (B, T, S)`` → logits ``(B, T, n)``, value
        ``(B, T)``, α ``(B, T, M)`` and the LSTM states."""
        parts = split_modalities(tactile, self.dims)
        codes: dict[str, Tensor] = {}
        new_hidden: Hidden = {}
        for m in self.modalities:
            encoder = self.encoders[m]
            assert isinstance(encoder, TemporalEncoder)
            codes[m], new_hidden[m] = encoder.forward_steps(
                parts[m], None if hidden is None else hidden[m]
            )
        fused = self.fusion(codes)
        alpha = self.fusion.last_alpha
        assert alpha is not None
        x = torch.cat([fused, state], dim=-1)
        logits = self.actor(x)
        value = self.critic(x).squeeze(-1)
        return logits, value, alpha, new_hidden


def masked_policy(logits: Tensor, mask: Tensor, epsilon: float | Tensor) -> tuple[Tensor, Tensor]:
    """(π_H over admissible options, the ε-mixture actually executed): inadmissible options get
    probability 0 in both; the mixture adds ε spread uniformly over the admissible ones."""
    masked = logits.masked_fill(~mask, float("-inf"))
    pi = torch.softmax(masked, dim=-1)
    uniform = mask.float() / mask.float().sum(dim=-1, keepdim=True).clamp_min(1.0)
    return pi, (1.0 - epsilon) * pi + epsilon * uniform
