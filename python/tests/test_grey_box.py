"""Grey-box learning from Python: bomhe.learn with a symbolic "model" (a file, or a traced SymbolicModel)
gives the CLI's result, warns (UserWarning and result.warnings) that the reactor's k2 is poorly determined
from 120 samples, and its saved result runs in `bomhe estimate --model` at the learned constants."""
import json
import pickle
import warnings

import numpy as np
import pytest

import bomhe
from bomhe import sym
from conftest import SOURCE_DIR, read_csv

REACTOR_FILE = SOURCE_DIR / "docs" / "examples" / "reactor.json"
CONSTANTS = {"k1": 0.5, "km1": 0.05, "k2": 0.2, "km2": 0.01, "RT": 32.84}
SPEC = {"free": {"k1": [0.05, 5], "k2": [0.02, 2]}, "budget": 12, "refine_starts": 1, "seed": 1}


@pytest.fixture(scope="module")
def record():
    return bomhe.simulate("reactor", seed=1)  # the reference record: 120 steps


def learn_quietly(record, spec):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = bomhe.learn(record, spec, progress=False)
    return result, [str(w.message) for w in caught if issubclass(w.category, UserWarning)]


def test_k2_is_poorly_determined_from_120_samples(record):
    r, caught = learn_quietly(record, dict(SPEC, model=str(REACTOR_FILE)))
    assert isinstance(r, bomhe.GreyBoxLearnResult)
    assert r.theta_names == ["k1", "k2"]
    assert r.poorly_determined == ["k2"]
    assert any(m.startswith("k2 = ") for m in caught)
    kinds = {w["kind"] for w in r.warnings if w["constant"] == "k2"}
    assert "large-std-dev" in kinds
    assert r.std_dev[1] > 0.25 * r.theta[1]
    # The correlation is the covariance scaled by the standard deviations (numpy, independently).
    cov = r.covariance
    d = np.sqrt(np.diag(cov))
    np.testing.assert_allclose(r.correlation, cov / np.outer(d, d), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(d, r.std_dev, rtol=1e-12)
    assert r.constants["km1"] == 0.05 and r.constants["k2"] == r.theta[1]
    assert isinstance(r.model, bomhe.SymbolicModel)
    assert r.model.parameters["k2"] == r.theta[1]
    copy = pickle.loads(pickle.dumps(r))
    assert copy.constants == r.constants and copy.warnings == r.warnings


def test_a_traced_model_learns_as_its_file(record):
    traced = sym.model(states=["cA", "cB", "cC"], outputs=["P"], parameters=CONSTANTS,
                       definitions=None,
                       ode=lambda x, u, p: [-(p.k1 * x[0] - p.km1 * x[1] * x[2]),
                                            (p.k1 * x[0] - p.km1 * x[1] * x[2]) - 2 * (p.k2 * x[1] * x[1] - p.km2 * x[2]),
                                            (p.k1 * x[0] - p.km1 * x[1] * x[2]) + (p.k2 * x[1] * x[1] - p.km2 * x[2])],
                       output=lambda x, p: [p.RT * (x[0] + x[1] + x[2])], sample_time=0.25,
                       integrator={"method": "rk4", "steps": 2})
    settings = json.loads(REACTOR_FILE.read_text())
    spec = dict(SPEC, model=traced, Q=settings["Q"], R=settings["R"], P0=settings["P0"], x0=settings["x0"],
                horizon=settings["horizon"])
    a, _ = learn_quietly(record, spec)
    b, _ = learn_quietly(record, dict(SPEC, model=str(REACTOR_FILE), state_bounds=False))
    np.testing.assert_allclose(a.theta, b.theta, rtol=1e-6)


def test_the_saved_result_estimates_at_the_learned_constants(record, cli, tmp_path):
    r, _ = learn_quietly(record, dict(SPEC, model=str(REACTOR_FILE)))
    r.save(tmp_path / "result.json")
    saved = json.loads((tmp_path / "result.json").read_text())
    assert saved["constants"]["k2"]["poorly_determined"] is True
    bomhe.write_record(tmp_path / "rec.csv", record)
    cli("estimate", "--model", tmp_path / "result.json", "--record", tmp_path / "rec.csv", "-o", tmp_path / "est.csv")
    est = read_csv(tmp_path / "est.csv")
    np.testing.assert_allclose(est["xhat1"], r.x_hat[:, 0], rtol=1e-9, atol=1e-12)


def test_bad_grey_box_specs_name_the_field(record):
    with pytest.raises(ValueError, match=r"free\.k3.*valid names: k1, km1, k2, km2, RT"):
        bomhe.learn(record, {"model": str(REACTOR_FILE), "free": {"k3": [0, 1]}}, progress=False)
    with pytest.raises(ValueError, match="budget"):
        bomhe.learn(record, dict(SPEC, model=str(REACTOR_FILE)), budget=0, progress=False)


def test_solver_options_by_their_cxx_names(record, cli, tmp_path):
    assert "sqp.max_iterations" in bomhe.solver_option_names()
    d = bomhe.read_model(REACTOR_FILE)
    kw = dict(Q=d["Q"], R=d["R"], P0=d["P0"], x0=d["x0"], horizon=d["horizon"], bounds=d["bounds"])
    full = bomhe.estimate(record, d["model"], **kw)
    rti = bomhe.estimate(record, d["model"], solver_options={"sqp.real_time_iterations": 1}, **kw)
    assert all(w.iterations == 1 for w in rti.windows if w.solver == "sqp")
    assert sum(w.iterations for w in full.windows) > len(full.windows)
    # The CLI's --solver-option gives the same estimates.
    bomhe.write_record(tmp_path / "rec.csv", record)
    cli("estimate", "--model", REACTOR_FILE, "--record", tmp_path / "rec.csv", "-o", tmp_path / "est.csv",
        "--solver-option", "sqp.real_time_iterations=1")
    est = read_csv(tmp_path / "est.csv")
    np.testing.assert_allclose(est["xhat1"], rti.x_hat[:, 0], rtol=1e-12, atol=1e-15)
    online = bomhe.MovingHorizonEstimator(d["model"], solver_options={"sqp.exact_hessian_after": 0,
                                                                      "ipopt.warm_start": False}, **kw)
    online.step(record.y[0])
    with pytest.raises(ValueError, match=r"unknown solver option \"sqp.maxiter\".*sqp\.max_iterations"):
        bomhe.estimate(record, d["model"], solver_options={"sqp.maxiter": 3}, **kw)
    with pytest.raises(ValueError, match=r"sqp\.max_iterations=0"):
        bomhe.estimate(record, d["model"], solver_options={"sqp.max_iterations": 0}, **kw)
    kw.pop("bounds")
    with pytest.raises(ValueError, match="method \"mhe\" only"):
        bomhe.estimate(record, d["model"], method="ekf", solver_options={"sqp.tol": 1e-6}, **kw)
