"""Python in a notebook: objects pickle and deep-copy (through their JSON form, bit for bit), a model
file's path works wherever a model does, one set of defaults with the CLI (the same numbers on the
same inputs), the EKF's own summary, transposed arrays blamed on the right argument, and every
argument checked with the CLI's ranges and messages."""
import copy
import json
import pickle

import numpy as np
import pytest

import bomhe
from conftest import read_csv


@pytest.fixture(scope="module")
def files(tmp_path_factory, cli):
    """A leak record, its true model file (x0 = 0) and a heat record, written by the CLI."""
    d = tmp_path_factory.mktemp("notebook")
    cli("simulate", "--system", "leak", "--seed", 5, "--steps", 50, "-o", d / "leak.csv", "--model-out", d / "leak.json")
    cli("simulate", "--system", "heat", "--seed", 5, "--steps", 80, "-o", d / "heat.csv", "--model-out", d / "heat.json")
    m = json.loads((d / "leak.json").read_text())
    m["P0"] = "diffuse"
    (d / "diffuse.json").write_text(json.dumps(m))
    return d


def roundtrips(obj):
    return [pickle.loads(pickle.dumps(obj)), copy.deepcopy(obj), copy.copy(obj)]


def equal_arrays(a, b, names):
    for n in names:
        x, y = getattr(a, n), getattr(b, n)
        if isinstance(x, np.ndarray):
            np.testing.assert_array_equal(x, y, err_msg=n)
        else:
            assert x == y or (x != x and y != y), n


@pytest.mark.parametrize("method", ["mhe", "kf"])
@pytest.mark.parametrize("model_file", ["leak.json", "diffuse.json", "heat.json"])
def test_cli_and_python_defaults_give_the_same_numbers(files, cli, tmp_path, method, model_file):
    """One set of defaults: `bomhe estimate --model m.json` and bomhe.estimate(record, "m.json") with
    nothing else given (x0 estimated for the record, the file's P0 — diffuse sized from the record —,
    Q, R, horizon) give the same estimates bit for bit."""
    record_file = files / ("heat.csv" if model_file == "heat.json" else "leak.csv")
    out = tmp_path / "e.csv"
    cli("estimate", "--record", record_file, "--model", files / model_file, "--method", method, "-o", out)
    csv = read_csv(out)
    r = bomhe.estimate(bomhe.read_record(record_file), files / model_file, method=method)
    for i in range(r.x_hat.shape[1]):
        np.testing.assert_array_equal(r.x_hat[:, i], csv["xhat%d" % (i + 1)])
        np.testing.assert_array_equal(r.x_variance[:, i], csv["var_x%d" % (i + 1)])
    # The model file's own x0 is `--x0 model`, and read_model's dict passes it explicitly.
    cli("estimate", "--record", record_file, "--model", files / model_file, "--method", method, "--x0", "model",
        "-o", out)
    r0 = bomhe.estimate(bomhe.read_record(record_file), str(files / model_file), method=method, x0="model")
    np.testing.assert_array_equal(r0.x_hat[:, 0], read_csv(out)["xhat1"])


def test_validate_defaults_match_the_cli(files, cli, tmp_path):
    cli("validate", "--record", files / "leak.csv", "--model", files / "diffuse.json", "--json", tmp_path / "v.json")
    v = json.loads((tmp_path / "v.json").read_text())
    r = bomhe.validate(bomhe.read_record(files / "leak.csv"), files / "diffuse.json")
    np.testing.assert_array_equal(r.fit_percent, v["fit_percent"])
    assert r.log_likelihood == v["log_likelihood"]


def test_a_path_works_wherever_a_model_does(files):
    rec = bomhe.read_record(files / "leak.csv")
    by_path = bomhe.estimate(rec, files / "leak.json")  # a pathlib.Path
    by_str = bomhe.estimate(rec, str(files / "leak.json"))
    np.testing.assert_array_equal(by_path.x_hat, by_str.x_hat)
    online = bomhe.MovingHorizonEstimator(str(files / "leak.json"))
    settings = bomhe.read_model(files / "leak.json")
    explicit = bomhe.MovingHorizonEstimator(settings["model"], horizon=settings["horizon"], Q=settings["Q"],
                                            R=settings["R"], P0=settings["P0"], x0=settings["x0"])
    for y in rec.y[:10]:
        np.testing.assert_array_equal(online.step(y), explicit.step(y))
    sim = bomhe.simulate(files / "heat.json", u=bomhe.read_record(files / "heat.csv").u)
    assert sim.samples == 81
    assert bomhe.validate(rec, files / "leak.json").fit_percent.shape == (5,)
    with pytest.raises(ValueError, match="^model: expected a LinearModel, a Model or a model file's path, got int"):
        bomhe.estimate(rec, 3)


def test_the_filters_have_their_own_summary(files):
    rec = bomhe.read_record(files / "leak.csv")
    for method, name in (("kf", "Kalman filter"), ("ekf", "EKF")):
        r = bomhe.estimate(rec, files / "leak.json", method=method)
        assert isinstance(r.summary, bomhe.FilterSummary)
        assert r.summary.brief_report().startswith(name + ": 51 samples")
        assert "windows (" not in repr(r.summary) and r.summary.samples == 51
        assert r.summary.neg_log_likelihood == r.neg_log_likelihood
    assert isinstance(bomhe.estimate(rec, files / "leak.json").summary, bomhe.MheSummary)


def test_models_records_and_results_pickle_and_copy(files):
    rec = bomhe.read_record(files / "leak.csv")
    for r in roundtrips(rec):
        equal_arrays(r, rec, ["t", "u", "y", "x"])
    model = bomhe.read_model(files / "heat.json")["model"]
    for m in roundtrips(model):
        equal_arrays(m, model, ["A", "B", "C", "c"])
    for method in ("mhe", "kf"):
        e = bomhe.estimate(rec, files / "leak.json", method=method)
        for c in roundtrips(e):
            equal_arrays(c, e, ["method", "x_hat", "y_hat", "x_variance", "window_cost", "total_cost",
                                "neg_log_likelihood"])
            assert c.summary.brief_report() == e.summary.brief_report()
            assert [w.t for w in c.windows] == [w.t for w in e.windows]
    spec = {"base": str(files / "leak.json"), "free": [{"matrix": "A", "row": 1, "col": 1, "lo": 0, "hi": 1}],
            "budget": 5, "refine": False}
    learned = bomhe.learn(rec, spec, progress=False)
    learned.save(files / "learned.json")
    for c in roundtrips(learned):
        equal_arrays(c, learned, ["theta", "value", "bo_theta", "bo_value", "theta_names", "objective"])
        np.testing.assert_array_equal(c.estimates.x_hat, learned.estimates.x_hat)
        np.testing.assert_array_equal(c.history["value"], learned.history["value"])
        assert c.brief_report() == learned.brief_report()
        c.save(files / "again.json")  # the very file the original writes
        assert (files / "again.json").read_bytes() == (files / "learned.json").read_bytes()
    heat = bomhe.read_record(files / "heat.csv")
    ident = bomhe.identify(heat, order=3)
    ident.save(files / "ident.json")
    for c in roundtrips(ident):
        equal_arrays(c, ident, ["A", "B", "C", "K", "Q", "R", "P0", "x0", "singular_values", "order"])
        c.save(files / "ident2.json")
        assert (files / "ident2.json").read_bytes() == (files / "ident.json").read_bytes()
    val = bomhe.validate(heat, files / "heat.json")
    for c in roundtrips(val):
        equal_arrays(c, val, ["fit_percent", "log_likelihood", "autocorrelation", "cross_correlation", "P0"])
        assert c.report() == val.report()
    with pytest.raises(ValueError, match="^LearnResult.__setstate__: not the state of a bomhe LearnResult"):
        bomhe.LearnResult.__new__(bomhe.LearnResult).__setstate__(("{}",))


def f(x, u):
    return np.array([0.9 * x[0]])


def h(x):
    return x


def test_a_python_model_pickles_as_its_functions():
    m = bomhe.Model(f, h, 1, 0, 1, hessian="finite-difference")
    for c in roundtrips(m):
        assert (c.nx, c.nu, c.ny, c.hessian) == (1, 0, 1, "finite-difference")
        np.testing.assert_array_equal(c.f([2.0]), m.f([2.0]))


def test_transposed_arrays_blame_the_right_argument():
    t = np.arange(100.0)
    u, y = np.ones((100, 1)), np.ones((100, 2))
    with pytest.raises(ValueError, match=r"^y: expected 100 samples \(rows\), got shape \(2, 100\) \(transposed\?"):
        bomhe.Record(t, u.T, y.T)
    with pytest.raises(ValueError, match=r"^u: expected 100 samples \(rows\), got shape \(1, 100\) \(transposed\?"):
        bomhe.Record(t, u.T, y)
    with pytest.raises(ValueError, match=r"^u: expected 100 samples"):
        bomhe.Record(None, u.T, y)
    with pytest.raises(ValueError, match="^t: not increasing at sample 1: 2 after 3"):
        bomhe.Record([3.0, 2.0, 1.0], None, [1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="^t: not finite at sample 1"):
        bomhe.Record([0.0, np.nan, 1.0], None, [1.0, 2.0, 3.0])


def test_arguments_have_the_cli_ranges_and_messages(files, cli):
    rec = bomhe.read_record(files / "leak.csv")
    spec = {"base": str(files / "leak.json"), "free": [{"matrix": "A", "row": 1, "col": 1, "lo": 0, "hi": 1}],
            "budget": 3, "refine": False}
    for kw, message in ((dict(threads=-2), "^threads: -2 not in range 1 to 64$"),
                        (dict(threads=65), "^threads: 65 not in range 1 to 64$"),
                        (dict(budget=-1), "^budget: -1 not in range 1 to 100000$"),
                        (dict(budget=0), "^budget: 0 not in range 1 to 100000$"),
                        (dict(seed=-5), r'^seed: "-5" is not a seed \(an integer in 0..18446744073709551615\)$'),
                        (dict(seed=2**64), r'^seed: "18446744073709551616" is not a seed'),
                        (dict(seed=1.5), "^seed: expected an integer"),
                        (dict(threads=True), "^threads: expected an integer, got bool")):
        with pytest.raises(ValueError, match=message):
            bomhe.learn(rec, spec, progress=False, **kw)
    # The CLI says the same of its --seed.
    (files / "spec.json").write_text(json.dumps(spec))
    p = cli("learn", "--record", files / "leak.csv", "--spec", files / "spec.json", "-o", files / "x.json",
            "--seed", "-5", expect=2)
    assert 'is not a seed (an integer in 0..18446744073709551615)' in p.stderr
    top = bomhe.learn(rec, spec, progress=False, seed=2**64 - 1)
    assert np.isfinite(top.value)
    with pytest.raises(ValueError, match="^horizon: 0 not in range 1 to 1000000$"):
        bomhe.estimate(rec, files / "leak.json", horizon=0)
    with pytest.raises(ValueError, match=r'^seed: "-1" is not a seed'):
        bomhe.simulate("leak", seed=-1)
    with pytest.raises(ValueError, match="^steps: 0 not in range 1 to 10000000$"):
        bomhe.simulate("leak", steps=0)
