"""The prediction-error objective through the Python module: learn() from a spec, the result's K,
start_value, and validate() of the saved result with the innovation form's predictor."""
import json

import numpy as np

import bomhe

def test_python_learn_and_validate_use_the_gain(tmp_path):
    """The Python learn() runs the prediction-error objective from a spec, and validate() of its saved
    result uses the innovation form's predictor (a record simulated here: no data folder needed)."""
    rng = np.random.default_rng(5)
    T = 400
    u = rng.normal(size=T)
    e = 0.1 * rng.normal(size=T)
    x = np.zeros(2)
    y = np.zeros(T)
    A, B, C, K = np.array([[0.0, 1.0], [-0.6, 1.4]]), np.array([0.5, 1.0]), np.array([1.0, 0.0]), np.array([0.4, 0.3])
    for k in range(T):
        y[k] = C @ x + e[k]
        x = A @ x + B * u[k] + K * e[k]
    rec = tmp_path / "r.csv"
    with open(rec, "w") as f:
        f.write("t,u1,y1\n")
        for k in range(T):
            f.write("%d,%r,%r\n" % (k, u[k], y[k]))
    spec = json.dumps({"base": {"A": [[0, 0], [0, 0]], "B": [[0], [0]], "C": [[0, 0]], "Q": 1, "R": 1,
                                         "P0": 1}, "free": "observable-canonical", "initial": "subspace",
                                "objective": "prediction-error"})
    r = bomhe.learn(bomhe.read_record(str(rec)), spec)
    assert r.objective == "prediction-error" and r.K.shape == (2, 1)
    assert r.value <= r.start_value
    r.save(str(tmp_path / "res.json"))
    v = bomhe.validate(bomhe.read_record(str(rec)), str(tmp_path / "res.json"))
    # The one-step errors of the innovation form reach the noise level (σ = 0.1).
    assert 0.08 < v.one_step_rms[0] < 0.11
