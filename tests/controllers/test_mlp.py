import numpy as np

from neuroarm.controllers import MLP


def test_thesis_sizes():
    assert MLP(11, (20,), 7).n_params == 387
    assert MLP(2, (20,), 6).n_params == 186


def test_apply_matches_numpy_reference():
    mlp = MLP(5, (8, 4), 3)
    rng = np.random.default_rng(0)
    theta = rng.normal(size=(2, mlp.n_params)).astype(np.float32)
    x = rng.normal(size=(5, 2, 7)).astype(np.float32)  # (n_in, P, E)
    out = np.asarray(mlp.apply(theta, x))
    assert out.shape == (3, 2, 7)
    for p in range(2):
        i, h = 0, x[:, p, :].T
        sizes = mlp.sizes
        for k, (a, b) in enumerate(zip(sizes[:-1], sizes[1:])):
            w = theta[p, i:i + a * b].reshape(a, b); i += a * b
            bias = theta[p, i:i + b]; i += b
            h = h @ w + bias
            h = np.maximum(h, 0) if k < len(sizes) - 2 else 1 / (1 + np.exp(-h))
        np.testing.assert_allclose(out[:, p, :].T, h, rtol=1e-5, atol=1e-6)
