"""Rectified flow matching for SGDiT: the training pair, the loss (eq. (7)-(8)) and the Euler sampler (eq. (9)).

Time convention (the paper's): t = 0 is standard Gaussian noise, t = 1 is data::

    X_t = t X + (1 - t) eps,        V* = X - eps                                     (eq. 7)
    L_flow = MSE(V^, V*)   over feature dimensions and valid frames
    L_temp = MSE(D V^, D V*)  with D the first difference along frames, over adjacent pairs of valid frames
    L_gen  = L_flow + lambda_temp L_temp                                             (eq. 8)

Sampling integrates dX/dt = v(X, t) from t = 0 to 1 with K uniform Euler steps,
``t_k = k / K``, ``X^(k+1) = X^(k) + v(X^(k), t_k) / K`` for ``k = 0..K-1`` (eq. 9).  Classifier-free
guidance uses ``v = v_uncond + s (v_cond - v_uncond)`` (s = 1 is the conditional velocity alone).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import torch
from torch import Tensor


@dataclass(frozen=True)
class FlowLoss:
    """The terms of L_gen (scalar tensors): ``total = flow + lambda_temp * temp``."""

    total: Tensor
    flow: Tensor
    temp: Tensor


def interpolate(x1: Tensor, noise: Tensor, t: Tensor) -> tuple[Tensor, Tensor]:
    """``(X_t, V*)`` for data ``x1 (B, T, D)``, noise of the same shape and per-sequence times ``t (B,)``."""
    tt = t.to(x1.dtype).view(-1, *([1] * (x1.ndim - 1)))
    return tt * x1 + (1.0 - tt) * noise, x1 - noise


def flow_loss(predicted: Tensor, target: Tensor, frame_mask: Tensor, lambda_temp: float = 0.5) -> FlowLoss:
    """L_gen of velocities ``predicted, target (B, T, D)`` on valid frames ``frame_mask (B, T)`` (bool).

    Squared errors are averaged over the D features and over all valid frames of the batch (L_flow) and over all
    pairs ``(tau, tau + 1)`` with both frames valid (L_temp; 0 when there is no such pair).  Values on padded frames
    never enter either term.

    Raises:
        ValueError: mismatched shapes or no valid frame at all.
    """
    if predicted.shape != target.shape or predicted.shape[:2] != frame_mask.shape:
        raise ValueError(f"flow_loss: predicted {tuple(predicted.shape)}, target {tuple(target.shape)} and "
                         f"frame_mask {tuple(frame_mask.shape)} must agree as (B, T, D), (B, T, D), (B, T)")
    mask = frame_mask.to(predicted.dtype)
    count = mask.sum()
    if float(count) == 0:
        raise ValueError("flow_loss: the batch has no valid frame")
    width = predicted.shape[-1]
    error = torch.where(frame_mask[..., None], predicted - target, torch.zeros_like(predicted))
    flow = error.square().sum() / (count * width)
    pairs = frame_mask[:, 1:] & frame_mask[:, :-1]
    diff = torch.where(pairs[..., None], error[:, 1:] - error[:, :-1], torch.zeros_like(error[:, 1:]))
    pair_count = pairs.to(predicted.dtype).sum()
    temp = diff.square().sum() / (pair_count * width) if float(pair_count) > 0 else diff.sum() * 0.0
    return FlowLoss(flow + lambda_temp * temp, flow, temp)


Velocity = Callable[[Tensor, Tensor], Tensor]
"""``v(x (B, T, D), t (B,)) -> (B, T, D)``."""


def guided(conditional: Velocity, unconditional: Velocity | None, scale: float) -> Velocity:
    """Classifier-free guidance ``v_u + scale (v_c - v_u)``; ``scale == 1`` (or no ``unconditional``) is ``v_c``."""
    if scale == 1.0 or unconditional is None:
        if scale != 1.0:
            raise ValueError(f"guided: cfg scale {scale} needs an unconditional velocity")
        return conditional

    def velocity(x: Tensor, t: Tensor) -> Tensor:
        v_u = unconditional(x, t)
        return v_u + scale * (conditional(x, t) - v_u)

    return velocity


@torch.no_grad()
def euler_sample(velocity: Velocity, noise: Tensor, steps: int = 8) -> Tensor:
    """Integrate ``dX/dt = velocity(X, t)`` from ``X(0) = noise`` to t = 1 with ``steps`` uniform Euler steps.

    Raises:
        ValueError: ``steps < 1``.
    """
    if steps < 1:
        raise ValueError(f"euler_sample: need at least one step, got {steps}")
    x = noise
    for k in range(steps):
        t = torch.full((x.shape[0],), k / steps, dtype=x.dtype, device=x.device)
        x = x + velocity(x, t) / steps
    return x


__all__ = ["FlowLoss", "Velocity", "euler_sample", "flow_loss", "guided", "interpolate"]
