#!/usr/bin/env python3
"""Reference values for tests/test_gp_sklearn.cpp, computed with scikit-learn (offline only: CI does
not install sklearn; the values are stored in the test).

    /usr/bin/python3 tests/reference/sklearn_gp_reference.py > /tmp/ref.inc

The GP is ConstantKernel(s2) * RBF(length_scale=ell) + WhiteKernel(noise), normalize_y=False,
optimizer=None, alpha=0, on inputs in the unit cube and targets y - m (bomhe's fixed-mean mode with
prior mean m). Printed: the data, log_marginal_likelihood(theta, eval_gradient=True) at
theta = log([s2, ell_1..ell_d, noise]), and predict(return_std=True) at test points (sklearn's std
includes the WhiteKernel noise; bomhe's variance is the latent one).
"""
import numpy as np
import sklearn
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.gaussian_process.kernels import RBF, ConstantKernel, WhiteKernel


def data(n, d):
    # Deterministic, no RNG: a low-discrepancy-like lattice in [0, 1]^d.
    i = np.arange(n)[:, None]
    j = np.arange(d)[None, :]
    X = np.mod(0.1 + (i + 1) * (np.sqrt(2.0) + j * np.sqrt(3.0)) / 1.7, 1.0)
    y = np.sin(3.0 * X[:, 0]) + X.sum(axis=1) ** 2 + 0.5 * np.cos(5.0 * X[:, -1])
    return X, y


def fmt(v):
    return ", ".join(repr(float(x)) for x in np.ravel(v))


def case(name, n, d, s2, ell, noise, mean):
    X, y = data(n, d)
    kernel = ConstantKernel(s2, "fixed") * RBF(ell, "fixed") + WhiteKernel(noise, "fixed")
    gp = GaussianProcessRegressor(kernel=kernel, normalize_y=False, optimizer=None, alpha=0.0)
    gp.fit(X, y - mean)
    # theta for the gradient: the same kernel with free bounds (fixed hyperparameters have no theta).
    free = ConstantKernel(s2) * RBF(ell) + WhiteKernel(noise)
    gpf = GaussianProcessRegressor(kernel=free, normalize_y=False, optimizer=None, alpha=0.0)
    gpf.fit(X, y - mean)
    theta = np.log(np.concatenate([[s2], ell, [noise]]))
    assert np.allclose(np.exp(gpf.kernel_.theta), np.exp(theta))
    lml, grad = gpf.log_marginal_likelihood(theta, eval_gradient=True)
    Xs = np.mod(np.array([[0.33, 0.71, 0.05, 0.9][:d], [0.5] * d, [0.97, 0.12, 0.64, 0.3][:d]]), 1.0)
    mu, sd = gp.predict(Xs, return_std=True)
    print(f"// {name}: n = {n}, d = {d}, scikit-learn {sklearn.__version__}")
    print(f"const SklearnCase {name}{{{n}, {d}, {s2!r}, {{{fmt(ell)}}}, {noise!r}, {mean!r},")
    print(f"  {{{fmt(X.T)}}},  // X: n x d, column-major (coordinate by coordinate)")
    print(f"  {{{fmt(y)}}},")
    print(f"  {lml!r}, {{{fmt(grad)}}},")
    print(f"  {{{fmt(Xs.T)}}},  // test points: 3 x d, column-major")
    print(f"  {{{fmt(mu)}}}, {{{fmt(sd ** 2)}}}}};  // mean of y - m, predictive variance incl. noise")


case("kSmall", 8, 2, 1.7, np.array([0.3, 0.8]), 1e-3, 0.0)
case("kArd", 15, 4, 0.6, np.array([0.25, 0.5, 1.2, 0.4]), 2e-5, 1.5)
