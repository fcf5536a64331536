"""The HPDL network: per-modality LSTM codes over the episode's decisions → attention fusion
(eq. 2) → F̃; π_H(F̃, s) an MLP over [F̃, s] → option logits (eq. 3), and a value head (the
policy-gradient baseline).

Why the LSTM runs over *decisions*: each option-level observation already summarises the option's
1 kHz / 100 Hz signals in time- and frequency-domain statistics (:mod:`tdhl.features`); what a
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
        self.concat = config.fusion_mode == "concat"
        fused_dim = d * len(mods) if self.concat else d
        self.actor = _mlp(fused_dim + state_dim, config.hidden, n_options)
        self.critic = _mlp(fused_dim + state_dim, (128, 64), 1)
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
        if self.concat:  # Traditional HL-RL: side by side, no attention (α shown uniform)
            fused = torch.cat([codes[m] for m in self.modalities], dim=-1)
            n = len(self.modalities)
            alpha = torch.full((*fused.shape[:-1], n), 1.0 / n)
        else:
            fused = self.fusion(codes)
            alpha_or_none = self.fusion.last_alpha
            assert alpha_or_none is not None
            alpha = alpha_or_none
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


def _sigmoid(x: NDArray[np.float64]) -> NDArray[np.float64]:
    out: NDArray[np.float64] = 0.5 * (1.0 + np.tanh(0.5 * x))
    return out


NumpyHidden = dict[str, tuple[NDArray[np.float64], NDArray[np.float64]]]


class NumpyHPDL:
    """The same forward pass as :class:`HPDLNetwork` for one decision, in numpy (float64).

    Why: for a single observation torch's per-operator overhead dominates, while the arithmetic
    is a few matrix-vector products (`tdhl bench` keys ``hpdl_forward_torch_us`` /
    ``hpdl_forward_numpy_us``: 554 vs 119 µs on the development machine). Rollouts and
    ``predict`` use this path; training uses the torch module. Equality with the torch module
    is tested; build a new one after each update.
    """

    def __init__(self, net: HPDLNetwork) -> None:
        sd = {k: v.detach().double().numpy().copy() for k, v in net.state_dict().items()}
        self.modalities = net.modalities
        self.dims = net.dims
        self.single_modal = net.fusion.single_modal
        self.concat = net.concat
        offsets, start = {}, 0
        for m in MODALITIES:
            offsets[m] = (start, start + self.dims[m])
            start += self.dims[m]
        self.offsets = offsets
        self.lstm = {
            m: (
                sd[f"encoders.{m}.lstm.weight_ih_l0"],
                sd[f"encoders.{m}.lstm.weight_hh_l0"],
                sd[f"encoders.{m}.lstm.bias_ih_l0"] + sd[f"encoders.{m}.lstm.bias_hh_l0"],
                sd[f"encoders.{m}.proj.weight"],
                sd[f"encoders.{m}.proj.bias"],
                sd[f"fusion.proj.{m}.weight"],
                sd[f"fusion.proj.{m}.bias"],
                sd[f"fusion.w.{m}"][0],
            )
            for m in self.modalities
        }
        self.hidden_size = self.lstm[self.modalities[0]][1].shape[1]
        self.actor = [
            (sd[f"actor.{i}.weight"], sd[f"actor.{i}.bias"]) for i in range(0, len(net.actor), 2)
        ]

    def step(
        self,
        tactile: NDArray[Any],
        state: NDArray[Any],
        hidden: NumpyHidden | None,
    ) -> tuple[NDArray[np.float64], NumpyHidden]:
        """Normalised ``tactile (Σdims,)`` and ``state (S,)`` → option logits and next state."""
        tac = np.asarray(tactile, dtype=np.float64)
        new_hidden: NumpyHidden = {}
        feats: list[NDArray[np.float64]] = []
        scores: list[float] = []
        for m in self.modalities:
            w_ih, w_hh, b, p_w, p_b, f_w, f_b, att = self.lstm[m]
            lo, hi = self.offsets[m]
            if hidden is None:
                h = np.zeros(self.hidden_size)
                c = np.zeros(self.hidden_size)
            else:
                h, c = hidden[m]
            gates = w_ih @ tac[lo:hi] + w_hh @ h + b
            i, f, g, o = np.split(gates, 4)
            c = _sigmoid(f) * c + _sigmoid(i) * np.tanh(g)
            h = _sigmoid(o) * np.tanh(c)
            new_hidden[m] = (h, c)
            code = p_w @ h + p_b
            if self.concat:
                feats.append(code)
                continue
            feats.append(f_w @ code + f_b)
            scores.append(float(feats[-1] @ att))
        stacked = np.stack(feats)
        if self.concat:
            fused = stacked.reshape(-1)
        elif self.single_modal:
            fused = stacked.sum(axis=0)
        else:
            alpha = np.exp(np.asarray(scores) - max(scores))
            alpha /= alpha.sum()
            fused = alpha @ stacked
        x = np.concatenate([fused, np.asarray(state, dtype=np.float64)])
        for k, (w, bias) in enumerate(self.actor):
            x = w @ x + bias
            if k < len(self.actor) - 1:
                x = np.maximum(x, 0.0)
        return x, new_hidden


def numpy_masked_policy(
    logits: NDArray[np.float64], mask: NDArray[np.bool_], epsilon: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """numpy twin of :func:`masked_policy` for one decision."""
    if not mask.any():
        raise ValueError("no admissible option in the action mask (is the episode over?)")
    z = np.where(mask, logits, -np.inf)
    pi = np.exp(z - z[mask].max())
    pi /= pi.sum()
    uniform = mask / max(int(mask.sum()), 1)
    return pi, (1.0 - epsilon) * pi + epsilon * uniform
