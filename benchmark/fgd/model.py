"""Skeleton-aware convolutional autoencoder over the G1 kinematic tree (after EMAGE's ``VAESKConv``).

A *skeleton convolution* is a temporal convolution whose output channels of node ``j`` only see the input
channels of the nodes ``n`` with tree distance ``d(j, n) <= max_distance`` (2: the node, its parent and
grandparent, children and grandchildren, siblings).  As in EMAGE (from Deep-Motion-Editing) it is a dense
convolution over all ``J * C`` channels whose weight is multiplied by the fixed block mask
``[d(j, n) <= 2] (x) 1_{Cout x Cin}``.  (Gathering each neighbourhood and using a grouped convolution does
fewer multiplications, but measured 3x slower on CPU than the dense masked convolution.)

Encoder: ``len(channels)`` skeleton convolutions, kernel 4 / stride 2 / padding 1 (32 -> 16 -> 8 -> 4 frames),
LeakyReLU(0.2); skeleton pooling (mean over the nodes of each body group); a linear map of the flattened
``(groups, channels[-1], frames)`` block to the latent.  Decoder: the mirror image -- linear, un-pooling (every
node gets its group's features), transposed skeleton convolutions (kernel 4 / stride 2) back to 6 channels.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn


def tree_distances(parents: Sequence[int]) -> np.ndarray:
    """``(J, J)`` int64 number of edges between nodes of the tree given by ``parents`` (-1 for the root).

    ``d(i, j) = depth(i) + depth(j) - 2 depth(lca(i, j))``; parents must come before their children.
    """
    parents = np.asarray(parents, dtype=np.int64)
    count = parents.size
    if count == 0 or parents[0] != -1 or np.any(parents[1:] < 0) or np.any(parents[1:] >= np.arange(1, count)):
        raise ValueError(f"parents: expected a tree with the root first and parents before children, got {parents}")
    ancestors = np.zeros((count, count), dtype=bool)  # ancestors[i, k]: k is i or an ancestor of i
    depth = np.zeros(count, dtype=np.int64)
    for node in range(count):
        ancestors[node, node] = True
        if node:
            ancestors[node] |= ancestors[parents[node]]
            depth[node] = depth[parents[node]] + 1
    common = ancestors[:, None, :] & ancestors[None, :, :]
    lca_depth = np.max(np.where(common, depth[None, None, :], -1), axis=-1)
    return depth[:, None] + depth[None, :] - 2 * lca_depth


def neighbourhood_mask(parents: Sequence[int], max_distance: int = 2) -> np.ndarray:
    """``(J, J)`` bool, ``True`` where the tree distance is ``<= max_distance`` (the skeleton-conv mask)."""
    return tree_distances(parents) <= max_distance


class SkeletonConv(nn.Module):
    """Temporal (transposed) convolution restricted to tree neighbourhoods; ``(B, J*Cin, L) -> (B, J*Cout, L')``.

    Channel ``j * C + c`` is channel ``c`` of node ``j``.  The weight is multiplied by the fixed block mask
    ``mask (x) 1`` on every call, so masked-out blocks stay zero and get no gradient.
    ``L' = floor((L + 2 padding - kernel) / stride) + 1`` for a convolution, ``(L - 1) stride - 2 padding + kernel``
    for a transposed one.
    """

    def __init__(self, mask: np.ndarray, in_channels: int, out_channels: int, kernel: int = 4, stride: int = 2,
                 padding: int = 1, transpose: bool = False, negative_slope: float = 0.2) -> None:
        super().__init__()
        mask = np.asarray(mask, dtype=bool)
        nodes = mask.shape[0]
        self.stride, self.padding, self.transpose = stride, padding, transpose
        node_mask = torch.from_numpy(mask).float()  # [output node, input node]
        block = torch.kron(node_mask, torch.ones(out_channels, in_channels))  # (J*Cout, J*Cin)
        if transpose:  # conv_transpose1d weight is (in, out, k)
            block = block.T
        self.register_buffer("weight_mask", block[:, :, None].contiguous(), persistent=False)
        # Kaiming-uniform initialisation with each output node's true fan-in (its neighbourhood, not all J nodes).
        fan_in = node_mask.sum(dim=1) * in_channels * kernel  # (J,)
        bound = torch.sqrt(6.0 / ((1.0 + negative_slope ** 2) * fan_in)).repeat_interleave(out_channels)
        weight = (torch.rand(nodes * out_channels, nodes * in_channels, kernel) * 2.0 - 1.0) * bound[:, None, None]
        if transpose:
            weight = weight.transpose(0, 1)
        self.weight = nn.Parameter(weight.contiguous() * self.weight_mask)
        self.bias = nn.Parameter(torch.zeros(nodes * out_channels))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        weight = self.weight * self.weight_mask
        if self.transpose:
            return F.conv_transpose1d(x, weight, self.bias, self.stride, self.padding)
        return F.conv1d(x, weight, self.bias, self.stride, self.padding)


class SkeletonAutoencoder(nn.Module):
    """Skeleton-conv autoencoder of normalised windows ``(B, W, J, C)`` (see the module docstring).

    Args:
        parents: ``(J,)`` parent of each node, -1 for the root (``G1.body_parents``).
        groups: ``(J,)`` pooling group id of each node, ids ``0 .. G-1`` all used.
        window: frames per window ``W``, a multiple of ``2 ** len(channels)``.
        node_channels: input channels per node ``C`` (6).
        channels: channels per node after each stride-2 skeleton convolution.
        latent_dim: size of the latent vector of one window.
        max_distance: neighbourhood radius in tree edges.
    """

    def __init__(self, parents: Sequence[int], groups: Sequence[int], window: int = 32, node_channels: int = 6,
                 channels: Sequence[int] = (8, 16, 16), latent_dim: int = 64, max_distance: int = 2,
                 negative_slope: float = 0.2) -> None:
        super().__init__()
        groups = np.asarray(groups, dtype=np.int64)
        self.nodes = len(parents)
        self.num_groups = int(groups.max()) + 1
        if groups.shape != (self.nodes,) or set(groups.tolist()) != set(range(self.num_groups)):
            raise ValueError(f"groups: expected one id per node covering 0..G-1, got {groups.tolist()}")
        scale = 2 ** len(channels)
        if window % scale:
            raise ValueError(f"window: {window} frames is not a multiple of 2**{len(channels)} = {scale}")
        self.window, self.node_channels, self.channels = window, node_channels, tuple(channels)
        self.latent_frames = window // scale
        self.negative_slope = negative_slope
        mask = neighbourhood_mask(parents, max_distance)
        widths = (node_channels, *channels)
        self.down = nn.ModuleList(SkeletonConv(mask, a, b, negative_slope=negative_slope)
                                  for a, b in zip(widths[:-1], widths[1:], strict=True))
        self.up = nn.ModuleList(SkeletonConv(mask, b, a, transpose=True, negative_slope=negative_slope)
                                for a, b in zip(widths[-2::-1], widths[:0:-1], strict=True))
        counts = np.bincount(groups, minlength=self.num_groups)
        pool = np.zeros((self.num_groups, self.nodes), dtype=np.float32)
        pool[groups, np.arange(self.nodes)] = 1.0 / counts[groups]
        self.register_buffer("pool", torch.from_numpy(pool), persistent=False)
        self.register_buffer("group_of", torch.from_numpy(groups), persistent=False)
        flat = self.num_groups * channels[-1] * self.latent_frames
        self.to_latent = nn.Linear(flat, latent_dim)
        self.from_latent = nn.Linear(latent_dim, flat)

    def _act(self, x: torch.Tensor) -> torch.Tensor:
        return F.leaky_relu(x, self.negative_slope)

    def encode(self, x: torch.Tensor) -> torch.Tensor:
        """``(B, W, J, C)`` normalised windows -> ``(B, latent_dim)``."""
        batch = x.shape[0]
        h = x.permute(0, 2, 3, 1).reshape(batch, self.nodes * self.node_channels, self.window)
        for layer in self.down:
            h = self._act(layer(h))
        h = h.reshape(batch, self.nodes, self.channels[-1], self.latent_frames)
        pooled = torch.einsum("gj,bjcl->bgcl", self.pool, h)
        return self.to_latent(pooled.reshape(batch, -1))

    def decode(self, z: torch.Tensor) -> torch.Tensor:
        """``(B, latent_dim)`` -> ``(B, W, J, C)`` reconstructed normalised windows."""
        batch = z.shape[0]
        h = self._act(self.from_latent(z)).reshape(batch, self.num_groups, self.channels[-1], self.latent_frames)
        h = h.index_select(1, self.group_of).reshape(batch, self.nodes * self.channels[-1], self.latent_frames)
        for number, layer in enumerate(self.up):
            h = layer(h)
            if number < len(self.up) - 1:
                h = self._act(h)
        return h.reshape(batch, self.nodes, self.node_channels, self.window).permute(0, 3, 1, 2)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.decode(self.encode(x))
