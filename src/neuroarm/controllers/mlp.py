"""Fixed-topology MLP (thesis §3.4): ReLU hidden layers, sigmoid outputs.

The flat parameter vector holds, layer by layer, the weight matrix (n_in x n_out, row-major)
then the bias. Thesis multi-step net 11-20-7: 11*20 + 20 + 20*7 + 7 = 387 parameters.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp


def _batched_affine(x: jax.Array, w: jax.Array, b: jax.Array) -> jax.Array:
    """``w^T x + b`` per population member, features first: x (i, P, E), w (P, i, o), b (P, o) -> (o, P, E).

    Unrolled over the (small) input axis as broadcast multiply-adds over the contiguous episode
    axis: on CPU this is about 4x faster than XLA's batched dot on these tiny per-member matrices.
    """
    w = jnp.moveaxis(w, 0, -1)[..., None]  # (i, o, P, 1)
    out = b.T[:, :, None]
    for i in range(x.shape[0]):
        out = out + w[i] * x[i][None]
    return out


OUTPUTS = {"sigmoid": jax.nn.sigmoid, "softmax": lambda h: jax.nn.softmax(h, axis=0)}


@dataclasses.dataclass(frozen=True)
class MLP:
    """Layer sizes fix the parameter count; apply() is batched over a population axis.

    >>> MLP(11, (20,), 7).n_params
    387
    >>> MLP(2, (20,), 6).n_params
    186
    """

    n_in: int
    hidden: tuple[int, ...]
    n_out: int
    output: str = "sigmoid"  # output activation: "sigmoid" (each in (0, 1)) or "softmax" (over the outputs)

    def __post_init__(self) -> None:
        if self.output not in OUTPUTS:
            raise ValueError(f"output must be one of {sorted(OUTPUTS)}, got {self.output!r}")

    @property
    def sizes(self) -> tuple[int, ...]:
        return (self.n_in, *self.hidden, self.n_out)

    @property
    def n_params(self) -> int:
        s = self.sizes
        return sum(a * b + b for a, b in zip(s[:-1], s[1:]))

    def unflatten(self, theta: jax.Array) -> list[tuple[jax.Array, jax.Array]]:
        """Split ``theta`` (..., n_params) into [(W (..., n_in, n_out), b (..., n_out)), ...]."""
        layers, i = [], 0
        lead = theta.shape[:-1]
        for a, b in zip(self.sizes[:-1], self.sizes[1:]):
            w = theta[..., i : i + a * b].reshape(lead + (a, b))
            i += a * b
            layers.append((w, theta[..., i : i + b]))
            i += b
        return layers

    def apply(self, theta: jax.Array, x: jax.Array) -> jax.Array:
        """Outputs in (0, 1) (``softmax``: summing to 1 over the output axis).

        Args:
            theta: (P, n_params) one network per population member.
            x: (n_in, P, E) inputs, features first (the task-state layout).

        Returns:
            (n_out, P, E).
        """
        layers = self.unflatten(theta)
        h = x
        for k, (w, b) in enumerate(layers):
            h = _batched_affine(h, w, b)
            h = jax.nn.relu(h) if k < len(layers) - 1 else OUTPUTS[self.output](h)
        return h
