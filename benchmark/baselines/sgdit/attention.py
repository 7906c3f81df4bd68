"""The global-local transcript cross-attention of SGDiT (paper eqs. (4)-(6)).

For one head, with L2-normalised queries ``Q^_tau`` (motion frames) and keys ``K^_n`` (transcript tokens):

    S_tau,n   = gamma * <Q^_tau, K^_n>                              content scores (eq. 4)
    Pi^g      = maskedSoftmax_n(S)                                  global path
    b_tau,n   = -(u_tau - m_n - delta)^2 / (2 sigma^2)              Gaussian temporal log-prior (eq. 5)
    b~_tau,n  = max(b_tau,n, -kappa)
    Pi^l      = maskedSoftmax_n(S + b~)                             local path
    g_tau     = alpha * max_{n valid} exp(b_tau,n)                  temporal support, UNclipped prior (eq. 6)
    Pi        = (1 - g_tau) Pi^g + g_tau Pi^l
    out_tau   = sum_n Pi_tau,n V_n

``u_tau`` are motion-frame times and ``m_n = (s_n + e_n) / 2`` token-centre times, both in seconds from the
utterance onset.  The four scalars are learned per layer and per head through bounded maps of unconstrained raw
parameters: ``gamma = g0 + (g1 - g0) sigmoid(r)`` in [1, 16], ``sigma = s0 + (s1 - s0) sigmoid(r)`` in
[0.25, 2] s, ``delta = delta_max tanh(r)`` in [-0.5, 0.5] s, ``alpha = alpha_max sigmoid(r)`` in [0, 0.5].
Both paths share one token padding mask; a frame whose row has no valid token (no transcript, or a dropped
condition) gets all-zero weights, so the attention output is exactly 0 there (never NaN).
"""

from __future__ import annotations

import torch
from torch import Tensor, nn

from benchmark.baselines.sgdit.config import SGDiTConfig

#: Added to squared norms before the square root of the L2 normalisation.
NORM_EPS = 1e-6


def masked_softmax(logits: Tensor, mask: Tensor) -> Tensor:
    """Softmax over the last axis restricted to ``mask`` (True = valid); all-masked rows give all zeros.

    ``logits (..., N)``, ``mask`` broadcastable to it.  Masked entries are exactly 0; no ``-inf`` is used, so
    neither the values nor the gradients can become NaN.
    """
    lowest = torch.finfo(logits.dtype).min
    probs = torch.softmax(torch.where(mask, logits, torch.full_like(logits, lowest)), dim=-1)
    return probs * mask.to(probs.dtype)


def bounded(raw: Tensor, low: float, high: float) -> Tensor:
    """``low + (high - low) * sigmoid(raw)``: in ``[low, high]`` for every finite or infinite ``raw``."""
    return low + (high - low) * torch.sigmoid(raw)


class GlobalLocalCrossAttention(nn.Module):
    """Multi-head transcript cross-attention with the content (global) and time-prior (local) paths mixed by support.

    Args:
        config: the model configuration (``dim``, ``num_heads`` and the parameter bounds are used).
        text_dim: width of the memory ``h`` (default ``config.dim``: the projected transcript features H).
    """

    def __init__(self, config: SGDiTConfig, text_dim: int | None = None) -> None:
        super().__init__()
        self.config = config
        self.num_heads, self.head_dim = config.num_heads, config.head_dim
        memory = config.dim if text_dim is None else text_dim
        self.q = nn.Linear(config.dim, config.dim)
        self.k = nn.Linear(memory, config.dim)
        self.v = nn.Linear(memory, config.dim)
        self.out = nn.Linear(config.dim, config.dim)
        heads = config.num_heads
        # Raw (unconstrained) per-head parameters; 0 maps to the middle of each range (delta = 0).
        self.raw_gamma = nn.Parameter(torch.zeros(heads))
        self.raw_sigma = nn.Parameter(torch.zeros(heads))
        self.raw_delta = nn.Parameter(torch.zeros(heads))
        self.raw_alpha = nn.Parameter(torch.zeros(heads))

    def parameters_bounded(self) -> dict[str, Tensor]:
        """``{"gamma", "sigma" (s), "delta" (s), "alpha"}``, each ``(num_heads,)``, inside the configured bounds."""
        c = self.config
        return {
            "gamma": bounded(self.raw_gamma, *c.gamma_range),
            "sigma": bounded(self.raw_sigma, *c.sigma_range),
            "delta": c.delta_max * torch.tanh(self.raw_delta),
            "alpha": bounded(self.raw_alpha, 0.0, c.alpha_max),
        }

    def weights(self, q: Tensor, k: Tensor, frame_times: Tensor, token_centres: Tensor, token_mask: Tensor,
                use_prior: Tensor | None = None) -> Tensor:
        """The mixed attention weights ``Pi``, ``(B, H, T, N)``.

        Args:
            q: ``(B, H, T, c)`` per-head queries (not yet normalised).
            k: ``(B, H, N, c)`` per-head keys (not yet normalised).
            frame_times: ``(B, T)`` u_tau in seconds.
            token_centres: ``(B, N)`` m_n in seconds.
            token_mask: ``(B, N)`` bool, True for real (non-padding) tokens.
            use_prior: ``(B,)`` bool, False where the time-distance inputs are dropped (then Pi = Pi^g); None:
                everywhere True.
        """
        params = self.parameters_bounded()
        gamma, sigma, delta, alpha = (params[n].view(1, -1, 1, 1) for n in ("gamma", "sigma", "delta", "alpha"))
        q_hat = q * torch.rsqrt(q.square().sum(-1, keepdim=True) + NORM_EPS)
        k_hat = k * torch.rsqrt(k.square().sum(-1, keepdim=True) + NORM_EPS)
        scores = gamma * (q_hat @ k_hat.transpose(-1, -2))                               # (B, H, T, N)
        mask = token_mask[:, None, None, :]                                              # (B, 1, 1, N)
        gap = frame_times[:, None, :, None] - token_centres[:, None, None, :] - delta     # (B, H, T, N), s
        prior = -gap.square() / (2.0 * sigma.square())                                   # b (unclipped)
        clipped = prior.clamp(min=-self.config.kappa)                                    # b~
        global_w = masked_softmax(scores, mask)
        local_w = masked_softmax(scores + clipped, mask)
        lowest = torch.finfo(prior.dtype).min  # exp(lowest) = 0: a row without tokens has no support
        support = torch.where(mask, prior, lowest).amax(dim=-1, keepdim=True).exp()  # max_n exp(b) (B,H,T,1)
        g = alpha * support
        if use_prior is not None:
            g = g * use_prior.to(g.dtype).view(-1, 1, 1, 1)
        return (1.0 - g) * global_w + g * local_w

    def forward(self, x: Tensor, memory: Tensor, frame_times: Tensor, token_centres: Tensor, token_mask: Tensor,
                use_prior: Tensor | None = None) -> Tensor:
        """``(B, T, d)`` update from motion features ``x (B, T, d)`` and transcript memory ``memory (B, N, d_m)``.

        See :meth:`weights` for the other arguments; rows without any valid token give ``out(0)`` (the bias).
        """
        batch, frames, _ = x.shape
        tokens = memory.shape[1]
        q = self.q(x).view(batch, frames, self.num_heads, self.head_dim).transpose(1, 2)
        k = self.k(memory).view(batch, tokens, self.num_heads, self.head_dim).transpose(1, 2)
        v = self.v(memory).view(batch, tokens, self.num_heads, self.head_dim).transpose(1, 2)
        pi = self.weights(q, k, frame_times, token_centres, token_mask, use_prior)
        mixed = (pi @ v).transpose(1, 2).reshape(batch, frames, self.num_heads * self.head_dim)
        return self.out(mixed)


__all__ = ["NORM_EPS", "GlobalLocalCrossAttention", "bounded", "masked_softmax"]
