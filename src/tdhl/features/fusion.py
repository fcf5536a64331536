"""Temporal encoding and attention fusion of tactile modalities (paper §3.2.1 eq. 2, §3.4.1).

Eq. 2: each modality's vector is first projected to a common size ``d`` (``F_i = W_i·x_i + b_i``);
the weights are ``α_i = exp(w_iᵀF_i) / Σ_j exp(w_jᵀF_j)`` with learnable ``w_i`` (Xavier
initialised), and the fused vector is ``F̃ = Σ_i α_i F_i``.

Modalities are named as in :data:`tdhl.features.modalities.MODALITIES` and always handled in that
order (pressure, texture, temperature). Inputs are expected roughly unit-scaled (the extractor's
features are O(0.1–100); normalise them, e.g. with a running mean/std, before training).
"""

from __future__ import annotations

from collections.abc import Mapping

import torch
from torch import Tensor, nn

from tdhl.features.modalities import MODALITIES


def _xavier_(module: nn.Module) -> None:
    """Xavier-uniform on every weight matrix of ``module``, zeros on every bias."""
    for name, param in module.named_parameters(recurse=False):
        if param.dim() >= 2:
            nn.init.xavier_uniform_(param)
        elif name.startswith("bias"):
            nn.init.zeros_(param)


def _ordered(dims: Mapping[str, int]) -> tuple[str, ...]:
    """Modalities with a positive dimension, in canonical order; rejects unknown names."""
    unknown = [m for m in dims if m not in MODALITIES]
    if unknown:
        raise ValueError(f"unknown modalities {unknown!r}; expected names from {MODALITIES}")
    for m, n in dims.items():
        if int(n) != n or n < 0:
            raise ValueError(f"dims[{m!r}] must be a non-negative integer, got {n!r}")
    mods = tuple(m for m in MODALITIES if int(dims.get(m, 0)) > 0)
    if not mods:
        raise ValueError(f"dims must give at least one modality a positive size, got {dict(dims)}")
    return mods


def split_modalities(x: Tensor, dims: Mapping[str, int]) -> dict[str, Tensor]:
    """Split a concatenated feature tensor ``(..., Σ dims)`` (the layout of
    :meth:`~tdhl.features.modalities.ModalFeatures.as_vector`) into per-modality tensors."""
    sizes = [int(dims.get(m, 0)) for m in MODALITIES]
    if x.shape[-1] != sum(sizes):
        raise ValueError(f"last dim {x.shape[-1]} != sum of modality dims {sum(sizes)} ({dims})")
    parts = torch.split(x, sizes, dim=-1)
    return {m: t for m, t, n in zip(MODALITIES, parts, sizes, strict=True) if n > 0}


class TemporalEncoder(nn.Module):
    """LSTM over a sequence of per-tick feature vectors; returns the last hidden state projected
    to ``d_model``.

    Input ``(batch, time, in_dim)`` (batch first; a ``(batch, in_dim)`` input is one tick).
    Output ``(batch, d_model)``.
    """

    def __init__(self, in_dim: int, d_model: int, hidden_size: int = 64, num_layers: int = 1):
        super().__init__()
        for name, v in (("in_dim", in_dim), ("d_model", d_model), ("hidden_size", hidden_size)):
            if int(v) != v or v < 1:
                raise ValueError(f"TemporalEncoder.{name} must be an integer ≥ 1, got {v!r}")
        if int(num_layers) != num_layers or num_layers < 1:
            raise ValueError(
                f"TemporalEncoder.num_layers must be an integer ≥ 1, got {num_layers!r}"
            )
        self.in_dim = int(in_dim)
        self.d_model = int(d_model)
        self.lstm = nn.LSTM(self.in_dim, int(hidden_size), int(num_layers), batch_first=True)
        self.proj = nn.Linear(int(hidden_size), self.d_model)
        _xavier_(self.lstm)
        _xavier_(self.proj)

    def forward(self, x: Tensor) -> Tensor:
        if x.dim() == 2:
            x = x.unsqueeze(1)
        if x.dim() != 3 or x.shape[-1] != self.in_dim:
            raise ValueError(f"expected (batch, time, {self.in_dim}), got {tuple(x.shape)}")
        _, (h, _) = self.lstm(x)
        out: Tensor = self.proj(h[-1])
        return out

    def forward_steps(
        self, x: Tensor, hc: tuple[Tensor, Tensor] | None = None
    ) -> tuple[Tensor, tuple[Tensor, Tensor]]:
        """Every step's code: ``(batch, time, in_dim)`` → ``(batch, time, d_model)`` and the
        LSTM state after the last step (pass it back to continue the sequence one step later).
        Causal: step t's output depends on steps ≤ t only, so right-padding is harmless."""
        if x.dim() != 3 or x.shape[-1] != self.in_dim:
            raise ValueError(f"expected (batch, time, {self.in_dim}), got {tuple(x.shape)}")
        y, state = self.lstm(x, hc)
        out: Tensor = self.proj(y)
        return out, (state[0], state[1])


class AttentionFusion(nn.Module):
    """Eq. 2 attention fusion of modality vectors.

    Args:
        in_dims: input size per modality (modalities of size 0 or absent are not used).
        d_model: common size ``d`` of the projected vectors and of the output ``F̃``.
        single_modal: use pressure only (the paper's Single-Modal baseline); ``α`` is then
            identically 1. Also the behaviour whenever only one modality is present.

    ``forward`` takes a mapping modality → ``(..., in_dims[m])`` tensor (extra keys are ignored)
    and returns ``(..., d_model)``. After each call ``last_alpha`` holds the detached weights
    ``(..., n_modalities)`` in the order of ``modalities``.
    """

    last_alpha: Tensor | None

    def __init__(self, in_dims: Mapping[str, int], d_model: int, single_modal: bool = False):
        super().__init__()
        if int(d_model) != d_model or d_model < 1:
            raise ValueError(f"AttentionFusion.d_model must be an integer ≥ 1, got {d_model!r}")
        mods = _ordered(in_dims)
        if single_modal:
            if "pressure" not in mods:
                raise ValueError("single_modal=True needs a 'pressure' entry in in_dims")
            mods = ("pressure",)
        self.modalities: tuple[str, ...] = mods
        self.single_modal = len(mods) == 1
        self.d_model = int(d_model)
        self.proj = nn.ModuleDict({m: nn.Linear(int(in_dims[m]), self.d_model) for m in mods})
        self.w = nn.ParameterDict({m: nn.Parameter(torch.empty(1, self.d_model)) for m in mods})
        for m in mods:
            _xavier_(self.proj[m])
            nn.init.xavier_uniform_(self.w[m])
        self.last_alpha = None

    def forward(self, feats: Mapping[str, Tensor]) -> Tensor:
        missing = [m for m in self.modalities if m not in feats]
        if missing:
            raise ValueError(f"missing modalities {missing}; this fusion uses {self.modalities}")
        f = torch.stack([self.proj[m](feats[m]) for m in self.modalities], dim=-2)  # (..., M, d)
        if self.single_modal:
            alpha = torch.ones(f.shape[:-1], dtype=f.dtype, device=f.device)
        else:
            w = torch.cat([self.w[m] for m in self.modalities], dim=0)  # (M, d)
            alpha = torch.softmax((f * w).sum(dim=-1), dim=-1)  # (..., M)
        self.last_alpha = alpha.detach()
        out: Tensor = (alpha.unsqueeze(-1) * f).sum(dim=-2)
        return out


class TactileEncoder(nn.Module):
    """Per-modality :class:`TemporalEncoder` → :class:`AttentionFusion` → ``F̃`` (batch, d_model).

    Args:
        dims: feature size per modality, e.g. ``TactileFeatureExtractor.dims(config, n_pads)``.
        d_model: size of each encoded modality and of ``F̃``.
        hidden_size, num_layers: LSTM size.
        single_modal: encode and use pressure only (``α ≡ 1``).

    ``forward`` takes either a mapping modality → ``(batch, time, dims[m])`` or one concatenated
    tensor ``(batch, time, Σ dims)`` in :meth:`ModalFeatures.as_vector` order. Parameters are
    drawn from torch's global RNG, so construction is deterministic after ``torch.manual_seed``.
    """

    def __init__(
        self,
        dims: Mapping[str, int],
        d_model: int = 64,
        hidden_size: int = 64,
        num_layers: int = 1,
        single_modal: bool = False,
    ):
        super().__init__()
        mods = _ordered(dims)
        if single_modal:
            if "pressure" not in mods:
                raise ValueError("single_modal=True needs a 'pressure' entry in dims")
            mods = ("pressure",)
        self.dims: dict[str, int] = {m: int(dims.get(m, 0)) for m in MODALITIES}
        self.modalities = mods
        self.encoders = nn.ModuleDict(
            {m: TemporalEncoder(self.dims[m], d_model, hidden_size, num_layers) for m in mods}
        )
        self.fusion = AttentionFusion({m: d_model for m in mods}, d_model)

    @property
    def last_alpha(self) -> Tensor | None:
        """Detached attention weights ``(batch, n_modalities)`` of the latest forward."""
        return self.fusion.last_alpha

    def forward(self, x: Mapping[str, Tensor] | Tensor) -> Tensor:
        feats = split_modalities(x, self.dims) if isinstance(x, Tensor) else x
        enc = {m: self.encoders[m](feats[m]) for m in self.modalities}
        out: Tensor = self.fusion(enc)
        return out
