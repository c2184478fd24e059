"""Symbolic models from Python (bomhe.sym) and from files: a traced model equals the same model read from its
file bit for bit (tapes and outputs), read_model/write_model round-trip it, and it is a model like every
other (estimate, MovingHorizonEstimator, simulate, validate), checked against the built-in reactor and
the CLI."""
import json

import numpy as np
import pytest

import bomhe
from bomhe import sym

from conftest import SOURCE_DIR, read_csv

REACTOR_FILE = SOURCE_DIR / "docs" / "examples" / "reactor.json"
TAPES = ["f", "h", "f_jacobian", "h_jacobian", "f_hessian", "h_hessian"]
CONSTANTS = {"k1": 0.5, "km1": 0.05, "k2": 0.2, "km2": 0.01, "RT": 32.84}


def reactor_ode(x, u, p):
    cA, cB, cC = x
    r1 = p.k1 * cA - p.km1 * cB * cC
    r2 = p.k2 * cB * cB - p.km2 * cC
    return [-r1, r1 - 2 * r2, r1 + r2]


def traced_reactor():
    return sym.model(states=["cA", "cB", "cC"], outputs=["P"], parameters=CONSTANTS, ode=reactor_ode,
                     output=lambda x, p: [p.RT * (x[0] + x[1] + x[2])], sample_time=0.25,
                     integrator={"method": "rk4", "steps": 2})


@pytest.fixture(scope="module")
def record():
    return bomhe.simulate("reactor", seed=3)


def test_a_traced_model_equals_its_file_bit_for_bit():
    traced = traced_reactor()
    read = bomhe.read_model(str(REACTOR_FILE))["model"]
    assert isinstance(read, bomhe.SymbolicModel)
    for which in TAPES:
        assert traced.tape(which) == read.tape(which), which
    rng = np.random.default_rng(1)
    for _ in range(20):
        x = rng.uniform(0, 2, 3)
        np.testing.assert_array_equal(traced.f(x), read.f(x))
        np.testing.assert_array_equal(traced.h(x), read.h(x))
        np.testing.assert_array_equal(traced.jacobian_f(x), read.jacobian_f(x))
        np.testing.assert_array_equal(traced.jacobian_h(x), read.jacobian_h(x))
    # Symbols made beforehand and numpy's functions on them trace the same graph.
    cA, cB, cC = sym.symbols("cA cB cC")
    k1, km1, k2, km2, RT = sym.symbols(list(CONSTANTS))
    r1 = k1 * cA - km1 * cB * cC
    r2 = k2 * cB * cB - km2 * cC
    listed = sym.model(states=[cA, cB, cC], outputs="P", parameters=CONSTANTS, ode=[-r1, r1 - 2 * r2, r1 + r2],
                       output=[RT * (cA + cB + cC)], sample_time=0.25, integrator=2, definitions={"r1": r1, "r2": r2})
    for which in TAPES:
        assert listed.tape(which) == read.tape(which), which


def test_the_symbolic_reactor_estimates_as_the_built_in_one(record):
    ref = bomhe.reference_system("reactor")
    d = bomhe.read_model(str(REACTOR_FILE))
    for solver in ["sqp", "ipopt"]:
        a = bomhe.estimate(record, **d, solver=solver)
        b = bomhe.estimate(record, ref["model"], horizon=ref["horizon"], Q=ref["Q"], R=ref["R"], P0=ref["P0"],
                           x0=ref["x0"], bounds=(ref["bounds"]["x_lo"], ref["bounds"]["x_hi"]), solver=solver)
        assert a.summary.failed_windows == 0
        np.testing.assert_allclose(a.x_hat, b.x_hat, rtol=0, atol=1e-9)
    e = bomhe.estimate(record, d["model"], method="ekf", Q=d["Q"], R=d["R"], P0=d["P0"], x0=d["x0"])
    f = bomhe.estimate(record, ref["model"], method="ekf", Q=ref["Q"], R=ref["R"], P0=ref["P0"], x0=ref["x0"])
    np.testing.assert_allclose(e.x_hat, f.x_hat, rtol=0, atol=1e-9)
    # Online: one step at a time from Python gives the C++ loop's estimates exactly.
    traced = traced_reactor()
    mhe = bomhe.MovingHorizonEstimator(traced, horizon=10, Q=d["Q"], R=d["R"], P0=d["P0"], x0=d["x0"],
                                       bounds=(0, np.inf))
    online = np.array([mhe.step(y) for y in record.y])
    np.testing.assert_array_equal(online, mhe.run(record).x_hat)
    np.testing.assert_allclose(online, bomhe.estimate(record, **d).x_hat, rtol=0, atol=1e-12)


def test_read_model_and_write_model_round_trip(tmp_path):
    d = bomhe.read_model(str(REACTOR_FILE))
    bomhe.write_model(tmp_path / "a.json", **d)
    back = bomhe.read_model(str(tmp_path / "a.json"))
    for which in TAPES:
        assert back["model"].tape(which) == d["model"].tape(which), which
    for key in ["Q", "R", "P0", "x0"]:
        np.testing.assert_array_equal(back[key], d[key])
    assert back["horizon"] == d["horizon"]
    np.testing.assert_array_equal(back["bounds"]["x_lo"], d["bounds"]["x_lo"])
    text = json.loads((tmp_path / "a.json").read_text())
    assert text["format"] == "bomhe-symbolic-model"
    assert text["definitions"] == {"r1": "k1*cA - km1*cB*cC", "r2": "k2*cB*cB - km2*cC"}
    assert text["ode"] == ["-r1", "r1 - 2*r2", "r1 + r2"]
    bomhe.write_model(tmp_path / "b.json", **back)
    assert (tmp_path / "b.json").read_text() == (tmp_path / "a.json").read_text()
    # A traced model written and read back: the same tapes.
    traced = traced_reactor()
    bomhe.write_model(tmp_path / "t.json", traced, Q=1e-6, R=0.0625, P0=0.25)
    for which in TAPES:
        assert bomhe.read_model(str(tmp_path / "t.json"))["model"].tape(which) == traced.tape(which)
    # A model of Python callables has no file.
    py_model = bomhe.Model(lambda x, u: x, lambda x: x, 1, 0, 1)
    with pytest.raises(ValueError, match="Python callables has none"):
        bomhe.write_model(tmp_path / "c.json", py_model, Q=1, R=1, P0=1)


def test_every_function_evaluates_as_numpy():
    x1, x2, u = sym.symbols("x1 x2 u")
    m = sym.model(states=[x1, x2], inputs=[u], outputs=["y1", "y2"],
                  step=[sym.sqrt(x1) + sym.exp(-x2) * sym.log(1 + x1) + sym.sin(u) * sym.cos(x2),
                        sym.tan(0.3 * x1) - sym.tanh(x2) + sym.abs(x2 - 2) + sym.min(x1, x2) * sym.max(x1, u)
                        + sym.pow(x1, 1.5) + x2 ** 2 / 3],
                  output=[x1 * x2, -x1 ** 2])
    a, b, v = 0.7, 1.3, -0.4
    f = m.f([a, b], [v])
    assert f[0] == pytest.approx(np.sqrt(a) + np.exp(-b) * np.log(1 + a) + np.sin(v) * np.cos(b), rel=1e-15)
    assert f[1] == pytest.approx(np.tan(0.3 * a) - np.tanh(b) + abs(b - 2) + min(a, b) * max(a, v) + a ** 1.5
                                 + b ** 2 / 3, rel=1e-15)
    np.testing.assert_array_equal(m.h([a, b]), [a * b, -a ** 2])
    # NumPy's ufuncs call the expressions' own methods.
    e = np.sqrt(x1) + np.exp(x2)
    assert str(e) == "sqrt(x1) + exp(x2)"
    assert m.continuous is False and m.sample_time is None


def test_simulate_and_validate_take_a_symbolic_model(record, cli, tmp_path):
    traced = traced_reactor()
    sim = bomhe.simulate(traced, steps=20, x0=[0.5, 0.05, 0.0])
    np.testing.assert_allclose(np.diff(sim.t), 0.25)  # the model's sample time
    ref = bomhe.simulate(bomhe.reference_system("reactor")["model"], steps=20, x0=[0.5, 0.05, 0.0], dt=0.25)
    np.testing.assert_array_equal(sim.x, ref.x)
    bomhe.write_record(str(tmp_path / "rec.csv"), record)
    v = bomhe.validate(record, str(REACTOR_FILE))
    cli("validate", "--record", tmp_path / "rec.csv", "--model", REACTOR_FILE, "--json", tmp_path / "v.json")
    j = json.loads((tmp_path / "v.json").read_text())
    assert v.log_likelihood == pytest.approx(j["log_likelihood"], rel=1e-12)
    np.testing.assert_allclose(v.fit_percent, j["fit_percent"], rtol=1e-12)
    with pytest.raises(ValueError, match="not estimated"):
        bomhe.validate(record, traced, Q=1e-6, R=0.0625)
    w = bomhe.validate(record, traced, Q=1e-6, R=0.0625, P0=0.25, x0=[1, 0, 4])
    assert w.log_likelihood == pytest.approx(v.log_likelihood, rel=1e-12)
    # The CLI's estimate of the file equals Python's.
    cli("estimate", "--record", tmp_path / "rec.csv", "--model", REACTOR_FILE, "-o", tmp_path / "e.csv")
    est = read_csv(tmp_path / "e.csv")
    x_hat = bomhe.estimate(record, **bomhe.read_model(str(REACTOR_FILE))).x_hat
    for i in range(3):
        np.testing.assert_allclose(est["xhat%d" % (i + 1)], x_hat[:, i], rtol=1e-15, atol=0)


def test_errors_name_the_field(tmp_path):
    x = sym.symbol("x")
    with pytest.raises(ValueError, match=r'^ode\[0\]: unknown name "k3"$'):
        sym.model(states=["x"], outputs=["y"], ode=[x + sym.symbol("k3")], output=[x], sample_time=1)
    with pytest.raises(ValueError, match=r"^sample_time: "):
        sym.model(states=["x"], outputs=["y"], ode=[x], output=[x])
    with pytest.raises(ValueError, match=r"^ode: 1 expressions for 2 states"):
        sym.model(states=["x", "z"], outputs=["y"], ode=[x], output=[x], sample_time=1)
    with pytest.raises(ValueError, match=r'^output\[0\]: depends on the input "u"'):
        sym.model(states=["x"], inputs=["u"], outputs=["y"], step=[x], output=[x * sym.symbol("u")])
    with pytest.raises(ValueError, match=r'duplicate name "x"'):
        sym.model(states=["x"], outputs=["y"], step=[x], output=[x], parameters={"x": 1.0})
    with pytest.raises(ValueError, match=r"^parameters.k: not a finite number"):
        sym.model(states=["x"], outputs=["y"], step=[x], output=[x], parameters={"k": float("nan")})
    with pytest.raises(ValueError, match=r"integrator.steps"):
        sym.model(states=["x"], outputs=["y"], ode=[x], output=[x], sample_time=1, integrator=0)
    with pytest.raises(ValueError, match="exactly one"):
        sym.model(states=["x"], outputs=["y"], output=[x])
    with pytest.raises(ValueError, match="not a valid name"):
        sym.symbol("2x")
    with pytest.raises(ValueError, match="not a valid name"):
        sym.symbol("exp")
    with pytest.raises(ValueError, match="must be finite"):
        x + float("inf")
    with pytest.raises(TypeError, match="no truth value"):
        bool(x)
    with pytest.raises(TypeError, match="cannot be compared"):
        max(x, 1.0)
    with pytest.raises(ValueError, match="takes 2 arguments"):
        sym.min(x)
    with pytest.raises(TypeError):
        x + "a"
    path = tmp_path / "typo.json"
    path.write_text(REACTOR_FILE.read_text().replace('"r1 - 2*r2"', '"r1 - 2*r3"'))
    with pytest.raises(ValueError, match=r'typo.json: ode\[1\]: column 8: unknown name "r3"$'):
        bomhe.read_model(str(path))
