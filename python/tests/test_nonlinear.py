"""A nonlinear model from Python (damped pendulum): MHE with bounds against the EKF, finite-difference
Jacobians against the analytic ones, and callbacks that raise."""
import numpy as np
import pytest

import bomhe

DT, G, B = 0.05, 9.81, 0.3


def f(x, u):
    return np.array([x[0] + DT * x[1], x[1] - DT * (G * np.sin(x[0]) + B * x[1])])


def h(x):
    return np.array([x[0]])


def jf(x, u):
    return np.array([[1.0, DT], [-DT * G * np.cos(x[0]), 1.0 - DT * B]])


def jh(x):
    return np.array([[1.0, 0.0]])


Q = np.diag([1e-5, 1e-3])
R = 0.02
SETTINGS = dict(Q=Q, R=R, P0=np.diag([0.5, 0.5]), x0=[0.3, 0.0], horizon=10)


@pytest.fixture(scope="module")
def record():
    truth = bomhe.Model(f, h, nx=2, nu=0, ny=1, jacobian_f=jf, jacobian_h=jh)
    return bomhe.simulate(truth, steps=80, x0=[1.2, 0.0], Q=Q, R=R, seed=4)


def rmse(a, b):
    return float(np.sqrt(np.mean((a[1:] - b[1:]) ** 2)))


def test_finite_difference_jacobians_match_the_analytic_ones():
    fd = bomhe.Model(f, h, 2, 0, 1)
    x = np.array([0.7, -1.3])
    np.testing.assert_allclose(fd.jacobian_f(x), jf(x, None), rtol=0, atol=1e-9)
    np.testing.assert_allclose(fd.jacobian_h(x), jh(x), rtol=0, atol=1e-9)
    np.testing.assert_array_equal(fd.f(x), f(x, None))
    assert not fd.is_linear and fd.hessian == "gauss-newton"


def test_mhe_with_bounds_against_the_ekf(record):
    model = bomhe.Model(f, h, 2, 0, 1, jacobian_f=jf, jacobian_h=jh)
    ekf = bomhe.estimate(record, model, method="ekf", **{k: v for k, v in SETTINGS.items() if k != "horizon"})
    lo, hi = np.array([-np.pi, -4.0]), np.array([np.pi, 4.0])
    mhe = bomhe.estimate(record, model, bounds=(lo, hi), **SETTINGS)
    assert mhe.summary.sqp_windows + mhe.summary.ipopt_windows == mhe.summary.windows
    assert mhe.summary.failed_windows == 0
    assert (mhe.x_hat >= lo - 1e-7).all() and (mhe.x_hat <= hi + 1e-7).all()
    e_mhe, e_ekf = rmse(record.x, mhe.x_hat), rmse(record.x, ekf.x_hat)
    assert e_mhe < 0.1 and e_ekf < 0.1, (e_mhe, e_ekf)
    assert e_mhe <= 1.2 * e_ekf, (e_mhe, e_ekf)
    np.testing.assert_allclose(mhe.y_hat[:, 0], mhe.x_hat[:, 0], rtol=0, atol=0)

    # Finite-difference Jacobians (and Hessians) give the same estimates to FD accuracy.
    fd = bomhe.Model(f, h, 2, 0, 1, hessian="finite-difference")
    mhe_fd = bomhe.estimate(record, fd, bounds=(lo, hi), **SETTINGS)
    np.testing.assert_allclose(mhe_fd.x_hat, mhe.x_hat, rtol=0, atol=1e-5)


def test_callback_that_raises_surfaces_as_its_exception(record):
    calls = {"n": 0}

    class ModelBroke(Exception):
        pass

    def bad_f(x, u):
        calls["n"] += 1
        if calls["n"] > 40:
            raise ModelBroke("f failed at call %d" % calls["n"])
        return f(x, u)

    model = bomhe.Model(bad_f, h, 2, 0, 1, jacobian_f=jf, jacobian_h=jh)
    with pytest.raises(ModelBroke, match="f failed at call 41"):
        bomhe.estimate(record, model, **SETTINGS)
    calls["n"] = 0
    with pytest.raises(ModelBroke):
        bomhe.estimate(record, model, method="ekf", Q=Q, R=R, P0=SETTINGS["P0"], x0=[0.0, 0.0])
    calls["n"] = -10**9  # the model works again after an error
    assert bomhe.estimate(record, model, **SETTINGS).x_hat.shape == (81, 2)

    online = bomhe.MovingHorizonEstimator(bomhe.Model(f, lambda x: 1 / 0, 2, 0, 1), **SETTINGS)
    with pytest.raises(ZeroDivisionError):
        online.step([0.1])


def test_wrong_return_shape_is_a_value_error(record):
    model = bomhe.Model(lambda x, u: np.zeros(3), h, 2, 0, 1)
    with pytest.raises(ValueError, match=r"^f \(return value\): expected length 2"):
        bomhe.estimate(record, model, method="ekf", Q=Q, R=R, P0=1, x0=[0.0, 0.0])
    with pytest.raises(ValueError, match="^f: must be callable"):
        bomhe.Model(1, h, 2, 0, 1)


def test_a_model_returning_nan_fails_windows_without_a_crash(record):
    calls = {"n": 0}

    def nan_f(x, u):
        calls["n"] += 1
        return np.full(2, np.nan) if calls["n"] > 40 else f(x, u)

    with pytest.warns(RuntimeWarning, match="^bomhe.Model: f returned a NaN or infinite value"):
        r = bomhe.estimate(record, bomhe.Model(nan_f, h, 2, 0, 1, jacobian_f=jf, jacobian_h=jh), **SETTINGS)
    assert r.summary.failed_windows > 0  # Ipopt 3.11 used to crash on such a trial point
    assert r.x_hat.shape == (81, 2)


def test_a_nonlinear_model_needs_x0(record):
    """x0 has no silent default for a nonlinear model: estimate, the online estimator and simulate ask
    for it (a linear model's x0 is estimated for the record, as `bomhe estimate` does)."""
    model = bomhe.Model(f, h, 2, 0, 1)
    for method in ("mhe", "ekf"):
        with pytest.raises(ValueError, match="^x0: needed for a nonlinear model"):
            bomhe.estimate(record, model, method=method, Q=Q, R=R, P0=1)
    with pytest.raises(ValueError, match="^x0: needed for a nonlinear model"):
        bomhe.MovingHorizonEstimator(model, Q=Q, R=R, P0=1)
    with pytest.raises(ValueError, match="^x0: needed for a nonlinear model"):
        bomhe.simulate(model, steps=5)
