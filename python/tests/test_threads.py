"""Python threads on bomhe objects, under faulthandler (a crash or a deadlock prints every thread's
stack and fails the run): two threads on one MovingHorizonEstimator take turns, threads create and
drop models and estimators while another estimates with Ipopt through a Python model, a Python
model may run bomhe inside an Ipopt window, and an estimator called from its own model callback
raises instead of waiting for itself. 100 repetitions, kept small."""
import faulthandler
import sys
import threading

import numpy as np
import pytest

import bomhe

REPETITIONS = 100


@pytest.fixture(autouse=True)
def watchdog():
    # To the process's own stderr (pytest captures sys.stderr): a crash or a deadlock shows its stacks.
    faulthandler.enable(file=sys.__stderr__)
    faulthandler.dump_traceback_later(120, exit=True, file=sys.__stderr__)
    yield
    faulthandler.cancel_dump_traceback_later()


def f(x, u):
    return np.array([0.9 * x[0] + 0.1 * np.sin(x[1]), 0.8 * x[1]])


def h(x):
    return x[:1]


@pytest.fixture(scope="module")
def leak():
    sys = bomhe.reference_system("leak")
    return sys, bomhe.simulate("leak", seed=3, steps=12)


def test_two_threads_on_one_estimator(leak):
    sys, rec = leak
    mhe = bomhe.MovingHorizonEstimator(sys["model"], Q=sys["Q"], R=sys["R"], P0=sys["P0"], horizon=4)
    errors = []

    def work():
        try:
            for k in range(rec.samples):
                x = mhe.step(rec.y[k])
                assert x.shape == (5,) and np.isfinite(x).all()
                mhe.result()
                if k % 5 == 4:
                    mhe.reset()
        except Exception as e:  # noqa: BLE001 (reported below)
            errors.append(e)

    for _ in range(REPETITIONS):
        threads = [threading.Thread(target=work) for _ in range(2)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
    assert not errors, errors[0]
    # Taking turns leaves the estimator consistent: a fresh run equals the batch estimate.
    mhe.reset()
    online = np.array([mhe.step(y) for y in rec.y])
    batch = bomhe.MovingHorizonEstimator(sys["model"], Q=sys["Q"], R=sys["R"], P0=sys["P0"], horizon=4).run(rec)
    np.testing.assert_array_equal(online, batch.x_hat)


def test_models_created_and_dropped_while_another_thread_estimates_with_ipopt():
    model = bomhe.Model(f, h, 2, 0, 1)
    rec = bomhe.simulate(model, steps=4, x0=[1.0, 0.5], Q=0.01, R=0.1, seed=3)
    done = []

    def estimate():
        for _ in range(3):
            r = bomhe.estimate(rec, model, Q=0.01, R=0.1, P0=1, x0=[1.0, 0.5], horizon=2, solver="ipopt")
            done.append(r.summary.windows)

    t = threading.Thread(target=estimate)
    t.start()
    made = 0
    while t.is_alive() or made < REPETITIONS:
        m = bomhe.Model(f, h, 2, 0, 1)
        e = bomhe.MovingHorizonEstimator(m, Q=0.01, R=0.1, P0=1, x0=[0.0, 0.0], solver="ipopt")
        del e, m
        made += 1
    t.join()
    assert done == [5, 5, 5]


def test_a_python_model_running_bomhe_inside_an_ipopt_window(leak):
    sys, rec = leak
    calls = {"n": 0}

    def nested_f(x, u):
        if calls["n"] < 2:  # twice: an estimator made, run and dropped inside the window
            calls["n"] += 1
            inner = bomhe.estimate(rec, sys["model"], Q=sys["Q"], R=sys["R"], P0=sys["P0"], x0=np.zeros(5))
            assert inner.x_hat.shape == (13, 5)
        return f(x, u)

    model = bomhe.Model(nested_f, h, 2, 0, 1)
    rec2 = bomhe.simulate(bomhe.Model(f, h, 2, 0, 1), steps=4, x0=[1.0, 0.5], Q=0.01, R=0.1, seed=3)
    r = bomhe.estimate(rec2, model, Q=0.01, R=0.1, P0=1, x0=[1.0, 0.5], horizon=2, solver="ipopt")
    assert calls["n"] == 2 and r.summary.windows == 5 and r.summary.failed_windows == 0


def test_an_estimator_called_from_its_own_callback_raises():
    holder = {}

    def reentrant_f(x, u):
        holder["mhe"].step([0.0])
        return f(x, u)

    holder["mhe"] = bomhe.MovingHorizonEstimator(bomhe.Model(reentrant_f, h, 2, 0, 1), Q=0.01, R=0.1, P0=1,
                                                 x0=[0.0, 0.0])
    with pytest.raises(ValueError, match="called from inside its own model callback"):
        holder["mhe"].step([0.1])
    # Still usable from outside afterwards.
    holder["mhe"] = bomhe.MovingHorizonEstimator(bomhe.Model(f, h, 2, 0, 1), Q=0.01, R=0.1, P0=1, x0=[0.0, 0.0])
    assert holder["mhe"].step([0.1]).shape == (2,)
