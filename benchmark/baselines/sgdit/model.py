"""The SGDiT velocity network ``v_theta(X_t, t, c)`` (paper Sec. "Speech-Grounded Diffusion Transformer").

Input tokens (eq. (3)): ``z_tau = W_r x_t,tau + A_tau + p_tau`` with ``A = Linear(LayerNorm(audio))`` the
acoustic features already interpolated to the motion frames and ``p`` a learned frame-position embedding, indexed
from the sequence's first frame (a training crop uses rows 0..L-1 wherever it starts in its clip; its place in the
utterance reaches the model through the frame times ``u`` of the cross-attention).  On the sample dataset indexing by
the frame of the utterance instead let the model memorise its training clips: best held-out loss 0.71 against
0.38 (1,500 steps of 16 x 128-frame crops).
The transcript memory is ``H = Linear(LayerNorm(text))``.  Each block (adaLN-Zero, Peebles & Xie's DiT)::

    (shift_i, scale_i, gate_i) for i = 1..3  from  Linear(SiLU(e_t)),  e_t the flow-time embedding
    z = z + gate_1 * SelfAttention(LN(z) * (1 + scale_1) + shift_1)              bidirectional, padding-masked
    z = z + gate_2 * CrossAttention(LN(z) * (1 + scale_2) + shift_2, H, u, m)    eqs. (4)-(6)
    z = z + gate_3 * FFN(LN(z) * (1 + scale_3) + shift_3)                        Linear-GELU-Linear

and a final adaLN-modulated LayerNorm and linear head give the ``(T, D)`` velocity.  Modulation and the head
start at zero, so the untrained network outputs 0.  Times ``u`` (frames) and ``m`` (token centres) are seconds
from the utterance onset.
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from benchmark.baselines.sgdit.attention import GlobalLocalCrossAttention
from benchmark.baselines.sgdit.config import SGDiTConfig


def timestep_embedding(t: Tensor, dim: int, max_period: float = 10_000.0) -> Tensor:
    """Sinusoidal embedding ``(B, dim)`` of flow times ``t (B,)`` in [0, 1] (scaled by 1000 as in DiT)."""
    half = dim // 2
    freqs = torch.exp(-math.log(max_period) * torch.arange(half, dtype=torch.float32, device=t.device) / half)
    angles = 1000.0 * t.float()[:, None] * freqs[None, :]
    return torch.cat([torch.cos(angles), torch.sin(angles)], dim=-1)


def sinusoidal_table(frames: int, dim: int, max_period: float = 10_000.0) -> Tensor:
    """``(frames, dim)`` Transformer sinusoids: column ``2i`` is ``sin(tau w_i)``, ``2i + 1`` is ``cos(tau w_i)`` with
    ``w_i = max_period^(-2i / dim)`` and ``tau`` the frame index."""
    position = torch.arange(frames, dtype=torch.float32)[:, None]
    freqs = torch.exp(-math.log(max_period) * torch.arange(0, dim, 2, dtype=torch.float32) / dim)
    table = torch.zeros(frames, dim)
    table[:, 0::2] = torch.sin(position * freqs)
    table[:, 1::2] = torch.cos(position * freqs[: dim // 2])
    return table


def modulate(x: Tensor, shift: Tensor, scale: Tensor) -> Tensor:
    """adaLN: ``x * (1 + scale) + shift`` with per-sequence ``shift, scale (B, d)``."""
    return x * (1.0 + scale[:, None, :]) + shift[:, None, :]


class SelfAttention(nn.Module):
    """Bidirectional multi-head self-attention over motion frames; padded frames are never attended to."""

    def __init__(self, config: SGDiTConfig) -> None:
        super().__init__()
        self.num_heads, self.head_dim = config.num_heads, config.head_dim
        self.qkv = nn.Linear(config.dim, 3 * config.dim)
        self.out = nn.Linear(config.dim, config.dim)

    def forward(self, x: Tensor, frame_mask: Tensor) -> Tensor:
        batch, frames, dim = x.shape
        qkv = self.qkv(x).view(batch, frames, 3, self.num_heads, self.head_dim).permute(2, 0, 3, 1, 4)
        attn = F.scaled_dot_product_attention(qkv[0], qkv[1], qkv[2], attn_mask=frame_mask[:, None, None, :])
        return self.out(attn.transpose(1, 2).reshape(batch, frames, dim))


class SGDiTBlock(nn.Module):
    """Self-attention, transcript cross-attention and feed-forward, each adaLN-modulated with a gated residual."""

    def __init__(self, config: SGDiTConfig) -> None:
        super().__init__()
        dim = config.dim
        self.norm1 = nn.LayerNorm(dim, elementwise_affine=False, eps=1e-6)
        self.self_attn = SelfAttention(config)
        self.norm2 = nn.LayerNorm(dim, elementwise_affine=False, eps=1e-6)
        self.cross_attn = GlobalLocalCrossAttention(config)
        self.norm3 = nn.LayerNorm(dim, elementwise_affine=False, eps=1e-6)
        self.ffn = nn.Sequential(nn.Linear(dim, config.ffn_dim), nn.GELU(approximate="tanh"),
                                 nn.Linear(config.ffn_dim, dim))
        self.modulation = nn.Sequential(nn.SiLU(), nn.Linear(dim, 9 * dim))

    def forward(self, z: Tensor, time: Tensor, memory: Tensor, frame_times: Tensor, token_centres: Tensor,
                frame_mask: Tensor, token_mask: Tensor, use_prior: Tensor | None) -> Tensor:
        s1, c1, g1, s2, c2, g2, s3, c3, g3 = self.modulation(time).chunk(9, dim=-1)
        z = z + g1[:, None, :] * self.self_attn(modulate(self.norm1(z), s1, c1), frame_mask)
        z = z + g2[:, None, :] * self.cross_attn(modulate(self.norm2(z), s2, c2), memory, frame_times,
                                                 token_centres, token_mask, use_prior)
        return z + g3[:, None, :] * self.ffn(modulate(self.norm3(z), s3, c3))


class SGDiT(nn.Module):
    """The SGDiT velocity network (see the module docstring)."""

    def __init__(self, config: SGDiTConfig) -> None:
        super().__init__()
        self.config = config
        dim = config.dim
        self.motion_in = nn.Linear(config.motion_dim, dim)                        # W_r
        self.audio_norm = nn.LayerNorm(config.audio_dim)
        self.audio_proj = nn.Linear(config.audio_dim, dim)
        self.text_norm = nn.LayerNorm(config.text_dim)
        self.text_proj = nn.Linear(config.text_dim, dim)
        self.position = nn.Parameter(torch.zeros(config.max_frames, dim))        # p_tau
        self.time_mlp = nn.Sequential(nn.Linear(config.time_embed_dim, dim), nn.SiLU(), nn.Linear(dim, dim))
        self.blocks = nn.ModuleList(SGDiTBlock(config) for _ in range(config.num_blocks))
        self.final_norm = nn.LayerNorm(dim, elementwise_affine=False, eps=1e-6)
        self.final_modulation = nn.Sequential(nn.SiLU(), nn.Linear(dim, 2 * dim))
        self.head = nn.Linear(dim, config.motion_dim)
        self.reset_parameters()

    def reset_parameters(self) -> None:
        """DiT initialisation: Xavier linears, N(0, 0.02) time MLP, zero modulation and head.  The learned frame
        positions start from sinusoids (:func:`sinusoidal_table`): their dot products then depend on the frame
        distance from the first step, so self-attention can find each frame's neighbours -- which removing the
        frame-wise noise needs -- without first learning the table.  (Started from N(0, 0.02), the demo model kept
        5x more frame-to-frame jitter after the same 600 training steps: FGD 3.01 against 2.09 on the sample
        dataset.)"""
        for module in self.modules():
            if isinstance(module, nn.Linear):
                nn.init.xavier_uniform_(module.weight)
                nn.init.zeros_(module.bias)
        with torch.no_grad():
            self.position.copy_(sinusoidal_table(*self.position.shape))
        for layer in (self.time_mlp[0], self.time_mlp[2]):
            nn.init.normal_(layer.weight, std=0.02)
        for block in self.blocks:
            nn.init.zeros_(block.modulation[-1].weight)
            nn.init.zeros_(block.modulation[-1].bias)
        for layer in (self.final_modulation[-1], self.head):
            nn.init.zeros_(layer.weight)
            nn.init.zeros_(layer.bias)

    def forward(self, x_t: Tensor, t: Tensor, audio: Tensor, text: Tensor, frame_times: Tensor,
                token_centres: Tensor, frame_mask: Tensor, token_mask: Tensor,
                keep_condition: Tensor | None = None) -> Tensor:
        """Velocity ``(B, T, D)``.

        Args:
            x_t: ``(B, T, D)`` noisy normalised motion at flow time ``t``.
            t: ``(B,)`` flow times in [0, 1] (0 noise, 1 data).
            audio: ``(B, T, D_a)`` acoustic features at the motion frames.
            text: ``(B, N, D_t)`` token embeddings (``N`` may be 0).
            frame_times: ``(B, T)`` u_tau = (tau - 1) / f + crop offset, seconds from the utterance onset.
            token_centres: ``(B, N)`` m_n = (s_n + e_n) / 2, seconds from the utterance onset.
            frame_mask: ``(B, T)`` bool, True for real (unpadded) frames.
            token_mask: ``(B, N)`` bool, True for real tokens.
            keep_condition: ``(B,)`` bool; False drops the acoustic features, the transcript features and the
                time-distance inputs of that sequence together (the CFG null condition).  None keeps all.

        Raises:
            ValueError: shapes that do not fit the configuration (e.g. ``T > max_frames``).
        """
        c = self.config
        batch, frames, width = x_t.shape
        if width != c.motion_dim or frames > c.max_frames or frames < 1:
            raise ValueError(f"SGDiT: x_t must be (B, T, {c.motion_dim}) with 1 <= T <= max_frames "
                             f"{c.max_frames}, got {tuple(x_t.shape)}; crop or split longer clips")
        if audio.shape != (batch, frames, c.audio_dim):
            raise ValueError(f"SGDiT: audio must be (B, T, D_a) = {(batch, frames, c.audio_dim)}, got "
                             f"{tuple(audio.shape)}; was the model trained with another audio encoder?")
        if text.ndim != 3 or text.shape[0] != batch or text.shape[2] != c.text_dim:
            raise ValueError(f"SGDiT: text must be (B, N, D_t) with D_t = {c.text_dim}, got {tuple(text.shape)}; "
                             "was the model trained with another text encoder?")
        keep = torch.ones(batch, dtype=torch.bool, device=x_t.device) if keep_condition is None else keep_condition
        audio_keep = keep & (c.modality != "text")
        text_keep = keep & (c.modality != "audio")
        acoustic = self.audio_proj(self.audio_norm(audio)) * audio_keep.to(x_t.dtype)[:, None, None]
        memory = self.text_proj(self.text_norm(text))
        token_mask = token_mask & text_keep[:, None]
        z = self.motion_in(x_t) + acoustic + self.position[:frames][None]
        time = self.time_mlp(timestep_embedding(t, c.time_embed_dim))
        for block in self.blocks:
            z = block(z, time, memory, frame_times, token_centres, frame_mask, token_mask, keep)
        shift, scale = self.final_modulation(time).chunk(2, dim=-1)
        return self.head(modulate(self.final_norm(z), shift, scale))


def count_parameters(model: nn.Module) -> int:
    """Number of trainable parameters."""
    return sum(p.numel() for p in model.parameters() if p.requires_grad)


__all__ = ["SGDiT", "SGDiTBlock", "SelfAttention", "count_parameters", "modulate", "sinusoidal_table",
           "timestep_embedding"]
