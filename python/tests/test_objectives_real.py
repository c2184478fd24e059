"""The prediction-error and simulation objectives against the classical toolchain on real records
(docs/learning-from-data.md, "Which objective when"): `identify --order auto` on the first half, a learn
from the subspace start in observable canonical form, `validate` on the second half, against baselines
computed here with numpy/scipy alone: ARX by least squares (na, nb = 1..10, chosen on the first half)
and OE by scipy (nb, nf = 1..4, chosen on the first half)."""
import json

import numpy as np
import pytest
from scipy import optimize, signal

from conftest import REAL_DATA

pytestmark = pytest.mark.accuracy

RECORDS = {  # name: (file, u column, y column, split)
    "dryer": ("daisy_dryer.csv", "u", "y", 500),
    "exchanger": ("daisy_exchanger.csv", "q_u", "th_y", 2000),
}
K0 = 10  # the first sample scored on the second half (every baseline has its past there)


def load(name):
    path = REAL_DATA / RECORDS[name][0]
    if not path.exists():
        pytest.skip("shared/data/real is absent")
    d = np.genfromtxt(path, delimiter=",", names=True)
    split = RECORDS[name][3]
    u, y = d[RECORDS[name][1]], d[RECORDS[name][2]]
    return u[:split], y[:split], u[split:2 * split], y[split:2 * split], d, split


def rms(e):
    e = e[np.isfinite(e)]
    return float(np.sqrt(np.mean(e ** 2)))


# ---- ARX: y_k + a_1 y_{k-1} + ... = b_1 u_{k-1} + ... + b_nb u_{k-nb} + d (one delay, as y = C x)
def arx_regressor(u, y, na, nb):
    n = len(y)
    cols = [-y[K0 - i:n - i] for i in range(1, na + 1)] + [u[K0 - 1 - j:n - 1 - j] for j in range(nb)]
    return np.column_stack(cols + [np.ones(n - K0)])


def arx_fit(u, y, na, nb):
    th, *_ = np.linalg.lstsq(arx_regressor(u, y, na, nb), y[K0:], rcond=None)
    return th


def arx_one_step(th, u, y, na, nb):
    return y[K0:] - arx_regressor(u, y, na, nb) @ th


def arx_free_run(th, u, y, na, nb):
    s = y.astype(float).copy()  # the first K0 samples measured, then the model's own outputs
    a, b, d = th[:na], th[na:na + nb], th[-1]
    for k in range(K0, len(y)):
        s[k] = -a @ s[k - na:k][::-1] + b @ u[k - nb:k][::-1] + d
    return y[K0:] - s[K0:]


def best_arx(u1, y1, u2, y2, free_run):
    """Orders chosen on the first half (fitted on its first two thirds, scored on the last third),
    refitted on the whole first half, scored on the second half from K0 on."""
    c = 2 * len(y1) // 3
    score = arx_free_run if free_run else arx_one_step
    best = None
    for na in range(1, 11):
        for nb in range(1, 11):
            th = arx_fit(u1[:c], y1[:c], na, nb)
            e = rms(score(th, u1, y1, na, nb)[c - K0:])
            if np.isfinite(e) and (best is None or e < best[0]):
                best = (e, na, nb)
    _, na, nb = best
    return rms(score(arx_fit(u1, y1, na, nb), u2, y2, na, nb)), (na, nb)


# ---- OE: y = B(q)/F(q) u + d + e, from the steady state of u_0, by scipy least squares
def oe_free_run(p, nb, nf, u):
    b, f = np.r_[0.0, p[:nb]], np.r_[1.0, p[nb:nb + nf]]
    return signal.lfilter(b, f, u, zi=signal.lfilter_zi(b, f) * u[0])[0] + p[-1]


def oe_fit(u, y, nb, nf):
    th = arx_fit(u, y, nf, nb)
    p0 = np.r_[th[nf:nf + nb], th[:nf], 0.0]
    if np.all(np.abs(np.roots(np.r_[1.0, p0[nb:nb + nf]])) < 1):
        p0[-1] = np.mean(y - oe_free_run(np.r_[p0[:-1], 0.0], nb, nf, u))
    else:
        p0[nb:nb + nf] = 0.0
        p0[-1] = np.mean(y)

    def res(p):
        if np.any(np.abs(np.roots(np.r_[1.0, p[nb:nb + nf]])) >= 1):
            return np.full(len(y) - K0, 1e3)
        return (y - oe_free_run(p, nb, nf, u))[K0:]

    return optimize.least_squares(res, p0, method="lm", max_nfev=2000).x


def best_oe(u1, y1, u2, y2):
    c = 2 * len(y1) // 3
    best = None
    for nf in range(1, 5):
        for nb in range(1, 5):
            p = oe_fit(u1[:c], y1[:c], nb, nf)
            e = rms((y1 - oe_free_run(p, nb, nf, u1))[c:])
            if np.isfinite(e) and (best is None or e < best[0]):
                best = (e, nb, nf)
    _, nb, nf = best
    p = oe_fit(u1, y1, nb, nf)
    return rms((y2 - oe_free_run(p, nb, nf, u2))[K0:]), (nb, nf)


# ---- bomhe
def write_half(d, split, part, path):
    rows = d[:split] if part == 0 else d[split:2 * split]
    names = d.dtype.names
    with open(path, "w") as f:
        f.write(",".join(names) + "\n")
        for r in rows:
            f.write(",".join(repr(float(v)) for v in r) + "\n")


def learned(cli, tmp_path, name, objective):
    u1, y1, u2, y2, d, split = load(name)
    est, val = tmp_path / "est.csv", tmp_path / "val.csv"
    write_half(d, split, 0, est)
    write_half(d, split, 1, val)
    cols = "t=t_s,u=%s,y=%s" % (RECORDS[name][1], RECORDS[name][2])
    cli("identify", "--record", est, "--columns", cols, "--order", "auto", "-o", tmp_path / "id.json")
    spec = tmp_path / "spec.json"
    spec.write_text(json.dumps({"base": "id.json", "free": "observable-canonical", "initial": "subspace",
                                "objective": objective, "offset": True}))
    out = cli("learn", "--record", est, "--columns", cols, "--spec", spec, "-o", tmp_path / "r.json", "-q")
    assert "start" in out.stdout and "->" in out.stdout  # start -> result
    cli("validate", "--record", val, "--columns", cols, "--model", tmp_path / "r.json", "--json",
        tmp_path / "v.json")
    model = json.loads((tmp_path / "r.json").read_text())
    return model, json.loads((tmp_path / "v.json").read_text()), (u1, y1, u2, y2)


def one_step_errors(model, x0, u, y):
    """The innovation form's predictor, run here from validate's x0 (independent of bomhe's pass)."""
    m = model["model"]
    A, B, C = np.array(m["A"]), np.array(m["B"]), np.array(m["C"])
    c = np.array(m.get("c", np.zeros(len(A))))
    K = np.array(m["K"])
    x, e = np.array(x0, float), np.zeros(len(y))
    for k in range(len(y)):
        e[k] = y[k] - C[0] @ x
        x = A @ x + B[:, 0] * u[k] + c + K[:, 0] * e[k]
    return e


@pytest.mark.parametrize("name", [
    "dryer",
    pytest.param("exchanger", marks=pytest.mark.xfail(
        strict=True, reason="n = 2 (identify --order auto): 1.026 x the best ARX (9, 10) on the second "
        "half, though its first-half fit is better than scipy's ARMAX(2, 2, 2); n >= 3 gives 0.99")),
])
def test_prediction_error_one_step_matches_arx(cli, tmp_path, name):
    model, v, (u1, y1, u2, y2) = learned(cli, tmp_path, name, "prediction-error")
    assert model["objective"] == "prediction-error" and "K" in model["model"]
    ours = rms(one_step_errors(model, v["x0_predictor"], u2, y2)[K0:])
    # validate's own one-step RMS (all samples) is this predictor's
    assert abs(v["one_step_rms"][0] - rms(one_step_errors(model, v["x0_predictor"], u2, y2))) < 1e-9
    arx, orders = best_arx(u1, y1, u2, y2, free_run=False)
    assert ours <= 1.02 * arx, "one-step RMS %.5g vs ARX%s %.5g (ratio %.4f)" % (ours, orders, arx, ours / arx)


@pytest.mark.parametrize("name", ["dryer", "exchanger"])
def test_simulation_free_run_matches_oe_and_arx(cli, tmp_path, name):
    model, v, (u1, y1, u2, y2) = learned(cli, tmp_path, name, "simulation")
    assert model["objective"] == "simulation" and "K" not in model["model"]
    ours = v["simulation_rms"][0]
    arx, arx_orders = best_arx(u1, y1, u2, y2, free_run=True)
    oe, oe_orders = best_oe(u1, y1, u2, y2)
    best = min(arx, oe)
    assert ours <= 1.02 * best, "simulation RMS %.5g vs ARX%s %.5g, OE%s %.5g (ratio %.4f)" % (
        ours, arx_orders, arx, oe_orders, oe, ours / best)

