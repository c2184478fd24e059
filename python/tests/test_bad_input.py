"""Bad input raises ValueError naming the argument (the CLI's message where the CLI has the case)."""
import json

import numpy as np
import pytest

import bomhe

A = np.array([[0.9, 0.1], [0.0, 0.8]])
C = np.array([[1.0, 0.0]])


@pytest.fixture
def model():
    return bomhe.LinearModel(A, None, C)


@pytest.fixture
def record():
    return bomhe.simulate(bomhe.LinearModel(A, None, C), steps=30, x0=[1, 1], Q=0.01, R=0.1, seed=1)


def test_wrong_shapes(model, record):
    with pytest.raises(ValueError, match=r"^C: expected shape \(n, 2\), got \(1, 3\)"):
        bomhe.LinearModel(A, None, np.ones((1, 3)))
    with pytest.raises(ValueError, match="^A: must be a non-empty square matrix"):
        bomhe.LinearModel(np.ones((2, 3)), None, C)
    with pytest.raises(ValueError, match=r"^u: expected 4 samples \(rows\), got shape \(3, 1\)"):
        bomhe.Record(np.arange(4.0), np.ones((3, 1)), np.ones((4, 1)))
    with pytest.raises(ValueError, match=r"^x0: expected length 2"):
        bomhe.estimate(record, model, Q=1, R=1, P0=1, x0=[0, 0, 0])
    with pytest.raises(ValueError, match="^y: expected length 1"):
        bomhe.MovingHorizonEstimator(model, Q=1, R=1, P0=1).step([1.0, 2.0])
    with pytest.raises(ValueError, match="^record has 1 measurement columns"):
        bomhe.estimate(record, bomhe.LinearModel(A, None, np.eye(2)), Q=1, R=1, P0=1)
    with pytest.raises(ValueError, match="^horizon: horizon N = 31 is longer than the record"):
        bomhe.estimate(record, model, horizon=31, Q=1, R=1, P0=1)


def test_nan_in_u():
    u = np.ones((4, 1))
    u[2, 0] = np.nan
    with pytest.raises(ValueError, match="^u: input u1 at sample 2 is not finite"):
        bomhe.Record(np.arange(4.0), u, np.ones((4, 1)))
    m = bomhe.LinearModel(A, np.ones((2, 1)), C)
    with pytest.raises(ValueError, match="input u1 at sample 0 is not finite"):
        bomhe.MovingHorizonEstimator(m, Q=1, R=1, P0=1).step([1.0], [np.nan])


def test_non_spd_covariances(model, record):
    with pytest.raises(ValueError, match="^process noise covariance Q: must be positive definite"):
        bomhe.estimate(record, model, Q=np.diag([1.0, -1.0]), R=1, P0=1)
    with pytest.raises(ValueError, match="^measurement noise covariance R: must be positive definite"):
        bomhe.estimate(record, model, Q=1, R=0, P0=1)
    with pytest.raises(ValueError, match="^prior covariance P0: must be symmetric"):
        bomhe.MovingHorizonEstimator(model, Q=1, R=1, P0=np.array([[1.0, 0.5], [0.0, 1.0]]))
    with pytest.raises(ValueError, match="^Q: missing"):
        bomhe.estimate(record, model, R=1, P0=1)


def test_wrong_dtypes(model, record):
    with pytest.raises(ValueError, match=r"^A: expected real numbers \(float64\), got dtype complex128"):
        bomhe.LinearModel(A.astype(complex), None, C)
    with pytest.raises(ValueError, match=r"^y: expected real numbers \(float64\), got dtype <U1"):
        bomhe.Record(None, None, np.array(["a", "b"]))
    with pytest.raises(ValueError, match=r"^Q: expected real numbers \(float64\), got dtype object"):
        bomhe.estimate(record, model, Q={"a": 1}, R=1, P0=1)
    # Integer arrays are real numbers: converted.
    assert bomhe.LinearModel(np.eye(2, dtype=int), None, np.array([[1, 0]])).A.dtype == np.float64


def test_non_contiguous_arrays(model):
    y = np.ones((10, 4))[:, ::2]
    assert not y.flags.c_contiguous and not y.flags.f_contiguous
    with pytest.raises(ValueError, match=r"^y: array is not contiguous \(numpy.ascontiguousarray"):
        bomhe.Record(np.arange(10.0), None, y)
    with pytest.raises(ValueError, match="^A: array is not contiguous"):
        bomhe.LinearModel(np.eye(4)[::2, ::2], None, C)


def test_bounds_and_options(model, record):
    with pytest.raises(ValueError, match="^state bounds: "):
        bomhe.estimate(record, model, Q=1, R=1, P0=1, bounds=([1, 1], [0, 0]))
    with pytest.raises(ValueError, match="^bounds: unknown key"):
        bomhe.estimate(record, model, Q=1, R=1, P0=1, bounds={"lo": 0})
    with pytest.raises(ValueError, match='^method: expected "mhe", "kf" or "ekf"'):
        bomhe.estimate(record, model, method="ukf", Q=1, R=1, P0=1)
    with pytest.raises(ValueError, match="^unknown reference system 'tank'"):
        bomhe.simulate("tank")


def test_file_errors_have_the_cli_message(tmp_path, cli, record):
    bad = tmp_path / "bad.json"
    bad.write_text('{"A": [[1, 0], [0, 1]], "C": [[1, 0]], "Q": 1, "R": -1, "P0": 1}')
    bomhe.write_record(str(tmp_path / "r.csv"), record)
    p = cli("estimate", "--record", tmp_path / "r.csv", "--model", bad, "-o", tmp_path / "e.csv", expect=2)
    with pytest.raises(ValueError) as e:
        bomhe.read_model(str(bad))
    assert p.stderr.strip() == "bomhe estimate: " + str(e.value)

    spec = tmp_path / "spec.json"
    spec.write_text(json.dumps({"base": str(bad), "free": "nonzeros_of_A", "bounds": [0, 1]}))
    p = cli("learn", "--record", tmp_path / "r.csv", "--spec", spec, "-o", tmp_path / "o.json", expect=2)
    with pytest.raises(ValueError) as e:
        bomhe.learn(record, str(spec), progress=False)
    assert p.stderr.strip() == "bomhe learn: " + str(e.value)

    spec.write_text(json.dumps({"base": {"A": [[0.5]], "C": [[1]]}, "free": "everything", "Q": 1, "R": 1, "P0": 1}))
    p = cli("learn", "--record", tmp_path / "r.csv", "--spec", spec, "-o", tmp_path / "o.json", expect=2)
    with pytest.raises(ValueError) as e:
        bomhe.learn(record, str(spec), progress=False)
    assert p.stderr.strip() == "bomhe learn: " + str(e.value)
    with pytest.raises(ValueError, match="^spec: field 'free': expected"):
        bomhe.learn(record, json.loads(spec.read_text()), progress=False)

    with pytest.raises(ValueError, match="missing.csv"):
        bomhe.read_record(str(tmp_path / "missing.csv"))
