"""bomhe.identify and bomhe.validate against `bomhe identify` and `bomhe validate` on the same record."""
import json
import re

import numpy as np
import pytest

import bomhe

# A seeded two-state, one-input, two-output system with an output offset (detrending matters).
A_TRUE = np.array([[0.9, 0.2], [-0.1, 0.7]])
B_TRUE = np.array([[0.5], [1.0]])
C_TRUE = np.array([[1.0, 0.0], [0.3, 1.0]])
C_OFFSET = np.array([0.2, -0.1])


@pytest.fixture(scope="module")
def record_file(tmp_path_factory):
    d = tmp_path_factory.mktemp("ident")
    rng = np.random.default_rng(12)
    u = rng.standard_normal((400, 1))
    model = bomhe.LinearModel(A_TRUE, B_TRUE, C_TRUE, c=C_OFFSET)
    rec = bomhe.simulate(model, u=u, x0=[1.0, -1.0], Q=1e-3, R=1e-3, seed=5)
    bomhe.write_record(str(d / "r.csv"), rec)
    # Both sides read the CSV with the same reader: the inputs are the same numbers.
    return d / "r.csv", bomhe.read_record(str(d / "r.csv"))


def model_file(path):
    with open(path) as f:
        j = json.load(f)
    return {k: np.asarray(v, dtype=float) for k, v in j.items() if k in ("A", "B", "C", "c", "Q", "R", "P0", "x0")}


@pytest.mark.parametrize("args,kwargs", [
    ((), {}),
    (("--order", 2, "--method", "moesp", "--block-rows", 8, "--no-detrend"),
     {"order": 2, "method": "moesp", "block_rows": 8, "detrend": False}),
    (("--method", "n4sid", "--order", 3), {"method": "n4sid", "order": np.int64(3)}),
])
def test_identify_matches_cli(record_file, cli, tmp_path, args, kwargs):
    path, rec = record_file
    out = tmp_path / "m.json"
    p = cli("identify", "--record", path, "-o", out, *args)
    r = bomhe.identify(rec, **kwargs)
    f = model_file(out)
    np.testing.assert_array_equal(r.A, f["A"])
    np.testing.assert_array_equal(r.B, f["B"])
    np.testing.assert_array_equal(r.C, f["C"])
    np.testing.assert_array_equal(r.Q, f["Q"])
    np.testing.assert_array_equal(r.R, f["R"])
    np.testing.assert_array_equal(r.P0, f["P0"])
    np.testing.assert_array_equal(r.x0, f["x0"])
    np.testing.assert_array_equal(r.c, f.get("c", np.zeros(r.order)))
    np.testing.assert_array_equal(r.model.A, r.A)
    np.testing.assert_array_equal(r.model.c, r.c)
    # What the CLI prints: order, block rows, singular values (%.6g), warnings.
    assert "order n = %d " % r.order in p.stdout and "block rows s = %d" % r.block_rows in p.stdout
    printed = [float(v) for v in re.search(r"singular values:(.*)", p.stdout).group(1).split()]
    np.testing.assert_allclose(r.singular_values, printed, rtol=1e-5)
    assert [w for w in p.stderr.splitlines() if "warning" in w] == \
        ["bomhe identify: warning: " + w for w in r.warnings]
    # save() writes the same file, byte for byte.
    r.save(str(tmp_path / "py.json"))
    assert (tmp_path / "py.json").read_text() == out.read_text()
    assert r.A.shape == (r.order, r.order) and r.K.shape == (r.order, 2) and r.S.shape == (r.order, 2)


def test_identify_recovers_the_system(record_file):
    """Independent checks: the true poles and the offset's steady state."""
    _, rec = record_file
    r = bomhe.identify(rec)
    assert r.order == 2 and r.warnings == []
    np.testing.assert_allclose(np.sort(np.linalg.eigvals(r.A).real), np.sort(np.linalg.eigvals(A_TRUE).real),
                               atol=0.03)
    np.testing.assert_allclose(r.u_mean, rec.u.mean(axis=0), rtol=1e-12)
    np.testing.assert_allclose(r.y_mean, rec.y.mean(axis=0), rtol=1e-12)
    # B, c and x0 minimise the free-run output error for the identified A, C: an independent least
    # squares whose columns are free runs of the model with one unknown set to 1 (superposition).
    u, y = rec.u, rec.y
    n, m = r.A.shape[0], u.shape[1]

    def free_run(x0, B, c):
        x, out = x0.copy(), []
        for k in range(len(y)):
            out.append(r.C @ x)
            x = r.A @ x + B @ u[k] + c
        return np.array(out).ravel()

    columns = []
    for j in range(n + n * m + n):
        th = np.zeros(n + n * m + n)
        th[j] = 1.0
        columns.append(free_run(th[:n], th[n:n + n * m].reshape(m, n).T, th[n + n * m:]))
    th, *_ = np.linalg.lstsq(np.array(columns).T, y.ravel(), rcond=None)
    np.testing.assert_allclose(r.x0, th[:n], rtol=1e-6, atol=1e-8)
    np.testing.assert_allclose(r.B, th[n:n + n * m].reshape(m, n).T, rtol=1e-6, atol=1e-8)
    np.testing.assert_allclose(r.c, th[n + n * m:], rtol=1e-6, atol=1e-8)
    for M in (r.Q, r.R, r.P0):
        assert np.all(np.linalg.eigvalsh(M) > 0)


def nan_array(v):
    return np.array([np.nan if x is None else x for x in v], dtype=float)


@pytest.mark.parametrize("cli_args,py_kwargs", [
    ((), {}),
    (("--x0", "model", "--P0", "diffuse", "--lags", 10), {"x0": "model", "P0": "diffuse", "lags": 10}),
])
def test_validate_matches_cli(record_file, cli, tmp_path, cli_args, py_kwargs):
    path, rec = record_file
    m = tmp_path / "m.json"
    cli("identify", "--record", path, "-o", m)
    cli("validate", "--record", path, "--model", m, "--json", tmp_path / "v.json", *cli_args)
    with open(tmp_path / "v.json") as f:
        j = json.load(f)
    ident = bomhe.identify(rec)
    for model in (str(m), m, ident, bomhe.read_model(str(m))):
        v = bomhe.validate(rec, model, **py_kwargs)
        for k in ("fit_percent", "one_step_rms", "simulation_rms", "whiteness_fraction_inside",
                  "cross_correlation_fraction_inside", "x0_simulation", "x0_predictor"):
            np.testing.assert_array_equal(getattr(v, k), nan_array(j[k]), err_msg=k)
        assert v.log_likelihood == j["log_likelihood"]
        assert (v.innovation_samples, v.diffuse_samples, v.band, v.lags) == \
            (j["innovation_samples"], j["diffuse_samples"], j["band"], j["lags"])
        assert v.P0_diffuse == j["P0_diffuse"]
        np.testing.assert_array_equal(v.autocorrelation.T, np.array(j["autocorrelation"]))
        cc = np.array(j["cross_correlation"])  # rows i*nu + j
        assert v.cross_correlation.shape == (2, 1, v.lags + 1)
        np.testing.assert_array_equal(v.cross_correlation.reshape(2, -1), cc)
    # Independent: fit % from the returned free-run outputs.
    y, yh = rec.y, v.y_simulated[: rec.samples]
    fit = 100 * (1 - np.linalg.norm(y - yh, axis=0) / np.linalg.norm(y - y.mean(axis=0), axis=0))
    np.testing.assert_allclose(v.fit_percent, fit, rtol=1e-10)
    assert np.all(v.fit_percent > 80)


def test_validate_a_bare_linear_model(record_file):
    _, rec = record_file
    r = bomhe.identify(rec)
    v1 = bomhe.validate(rec, r.model, Q=r.Q, R=r.R, P0=r.P0)
    v2 = bomhe.validate(rec, r)
    np.testing.assert_array_equal(v1.fit_percent, v2.fit_percent)
    assert v1.log_likelihood == v2.log_likelihood
    v3 = bomhe.validate(rec, r.model, Q=r.Q, R=r.R)  # P0 diffuse without a model file
    assert v3.P0_diffuse and v3.diffuse_samples > 0


def test_identify_bad_input(record_file, cli, tmp_path):
    path, rec = record_file
    for kwargs, name in [({"order": "two"}, "order"), ({"order": 0}, "order"), ({"order": True}, "order"),
                         ({"order": 2.0}, "order"), ({"method": "pem"}, "method"),
                         ({"block_rows": 1}, "block_rows"), ({"block_rows": 2.5}, "block_rows")]:
        with pytest.raises(ValueError, match="^" + name + "[: ]"):
            bomhe.identify(rec, **kwargs)
    # An order the data do not support: the CLI's message, with "record" for the file name.
    p = cli("identify", "--record", path, "-o", tmp_path / "m.json", "--order", 40, "--block-rows", 5, expect=2)
    with pytest.raises(ValueError) as e:
        bomhe.identify(rec, order=40, block_rows=5)
    msg = str(e.value)
    assert msg.startswith("record: ") and msg[len("record: "):] in p.stderr.replace(str(path) + ": ", "")
    assert not (tmp_path / "m.json").exists()
    # NaN in an input is refused (a missing output is not: test_identify_accepts_missing_outputs).
    u = rec.u.copy()
    u[3, 0] = np.nan
    with pytest.raises(ValueError, match="u1"):
        bomhe.identify(bomhe.Record(rec.t, u, rec.y))


def test_identify_accepts_missing_outputs(record_file, cli, tmp_path):
    """Missing outputs: the same model as the CLI on the same file, and close to the complete record's."""
    _, rec = record_file
    y = rec.y.copy()
    y[3, 0] = np.nan
    y[150:170, :] = np.nan
    y[300, 1] = np.nan
    gaps = bomhe.Record(rec.t, rec.u, y)
    bomhe.write_record(str(tmp_path / "g.csv"), gaps)
    cli("identify", "--record", tmp_path / "g.csv", "-o", tmp_path / "g.json", "--order", 2)
    r = bomhe.identify(bomhe.read_record(str(tmp_path / "g.csv")), order=2)
    np.testing.assert_array_equal(r.A, model_file(tmp_path / "g.json")["A"])
    full = bomhe.identify(rec, order=2)
    np.testing.assert_allclose(np.sort(np.linalg.eigvals(r.A).real), np.sort(np.linalg.eigvals(full.A).real),
                               atol=0.03)
    np.testing.assert_allclose(r.y_mean, np.nanmean(y, axis=0), rtol=1e-12)


def nile_local_level():
    import statsmodels.api as sm
    nile = sm.datasets.nile.load_pandas().data["volume"].to_numpy(dtype=float)
    model = sm.tsa.UnobservedComponents(nile, "local level", use_exact_diffuse=True)
    res = model.smooth([15099.0, 1469.1])  # the maximum-likelihood variances (Durbin & Koopman §2.10)
    return nile, res


def test_exact_diffuse_matches_statsmodels_on_the_nile(tmp_path):
    """The exact diffuse Kalman filter (Koopman-Durbin) against statsmodels' exact diffuse initialisation."""
    nile, res = nile_local_level()
    rec = bomhe.Record(np.arange(1871, 1971, dtype=float), None, nile.reshape(-1, 1))
    m = bomhe.LinearModel(np.eye(1), np.zeros((1, 0)), np.eye(1))
    v = bomhe.validate(rec, m, Q=1469.1, R=15099.0, P0="diffuse")
    assert v.diffuse_samples == res.nobs_diffuse == 1
    np.testing.assert_allclose(v.log_likelihood, res.llf, rtol=1e-11)
    e = bomhe.estimate(rec, m, method="kf", Q=1469.1, R=15099.0, P0="diffuse", smooth=True)
    np.testing.assert_allclose(e.log_likelihood, res.llf, rtol=1e-11)
    np.testing.assert_allclose(e.x_hat[:, 0], res.filtered_state[0], rtol=1e-11)
    np.testing.assert_allclose(e.x_variance[1:, 0], res.filtered_state_cov[0, 0, 1:], rtol=1e-9)
    np.testing.assert_allclose(e.x_smooth[:, 0], res.smoothed_state[0], rtol=1e-9)
    np.testing.assert_allclose(e.y_pred[1:, 0], res.forecasts[0, 1:], rtol=1e-11)
    # AIC in statsmodels' convention: -2 llf + 2 k (k = 2 here both ways: A/C and the predictor gain).
    np.testing.assert_allclose(v.aic, -2 * res.llf + 2 * v.parameters, rtol=1e-12)


def test_estimate_smoother_and_one_step_prediction_match_the_cli(record_file, cli, tmp_path):
    path, rec = record_file
    m = tmp_path / "m.json"
    cli("identify", "--record", path, "-o", m, "--order", 2)
    model = bomhe.read_model(str(m))
    for method in ("kf", "mhe"):
        out = tmp_path / ("e_%s.csv" % method)
        cli("estimate", "--record", path, "--model", m, "--method", method, "--x0", "model", "--smooth", "-o", out)
        with open(out) as f:
            names = f.readline().strip().split(",")
            table = np.array([[float(c) for c in line.split(",")] for line in f])
        col = {n: table[:, i] for i, n in enumerate(names)}
        e = bomhe.estimate(rec, method=method, smooth=True, **model)
        for i in range(2):
            np.testing.assert_allclose(e.x_smooth[:, i], col["xsmooth%d" % (i + 1)], rtol=1e-12, atol=1e-12)
        for i in range(2):
            np.testing.assert_allclose(e.y_smooth[:, i], col["ysmooth%d" % (i + 1)], rtol=1e-12, atol=1e-12)
            np.testing.assert_allclose(e.y_pred[:, i], col["ypred%d" % (i + 1)], rtol=1e-12, atol=1e-12)
        # Independent: the smoothed outputs are C x_{t|T}.
        np.testing.assert_allclose(e.y_smooth, e.x_smooth @ model["model"].C.T, rtol=1e-12, atol=1e-12)
    assert bomhe.estimate(rec, method="kf", **model).x_smooth is None


def test_validate_bad_input(record_file):
    _, rec = record_file
    r = bomhe.identify(rec)
    cases = [
        (dict(model=r.model), "Q"),
        (dict(model=r.model, Q=r.Q), "R"),
        (dict(model=r.model, Q=-np.eye(2), R=r.R), "Q"),
        (dict(model=r, R=np.ones((2, 2))), "R"),
        (dict(model=r, x0=[1.0]), "x0"),
        (dict(model=r.model, Q=r.Q, R=r.R, x0="model"), "x0"),
        (dict(model=r, P0="huge"), "P0"),
        (dict(model=r, P0=-1.0), "P0"),
        (dict(model=r, lags=0), "lags"),
        (dict(model=r, lags=400), "lags"),
        (dict(model=r, lags=2.5), "lags"),
        (dict(model=42), "model"),
        (dict(model=bomhe.LinearModel(np.eye(3) * 0.5, np.ones((3, 1)), np.ones((1, 3))), Q=1.0, R=1.0),
         "record"),  # "record has 2 measurement columns (y1..), but model has 1 outputs"
    ]
    for kw, name in cases:
        with pytest.raises(ValueError, match="^" + name + "[: ]"):
            bomhe.validate(rec, **kw)
    with pytest.raises(ValueError, match="nope.json"):
        bomhe.validate(rec, "nope.json")
