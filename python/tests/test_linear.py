"""Every function against the bomhe command (or the engine's Kalman filter) on the same inputs."""
import json

import numpy as np
import pytest

import bomhe
from conftest import read_csv


def test_version():
    assert bomhe.__version__ and bomhe.__version__[0].isdigit()


def test_simulate_matches_cli(leak_files):
    rec = bomhe.simulate("leak", seed=7)
    csv = read_csv(leak_files[0])
    assert rec.samples == len(csv["t"]) == 91
    np.testing.assert_array_equal(rec.t, csv["t"])
    for i in range(5):
        np.testing.assert_array_equal(rec.y[:, i], csv["y%d" % (i + 1)])
        np.testing.assert_array_equal(rec.x[:, i], csv["x%d" % (i + 1)])
    # The C++ CSV reader gives the same record.
    back = bomhe.read_record(str(leak_files[0]))
    np.testing.assert_array_equal(back.y, rec.y)
    assert back.y.shape == (91, 5) and back.u.shape == (91, 0)


def test_record_layout_and_views():
    t = np.arange(4.0)
    y = np.arange(8.0).reshape(4, 2)
    rec = bomhe.Record(t, None, y)
    np.testing.assert_array_equal(rec.y, y)
    assert rec.y.flags.c_contiguous and not rec.y.flags.owndata  # a view of the C++ record
    assert not rec.y.flags.writeable  # ... which is immutable
    assert rec.x is None and rec.nu == 0 and rec.ny == 2
    # Fortran-ordered input is accepted (copied with a transpose).
    rec2 = bomhe.Record(t, None, np.asfortranarray(y))
    np.testing.assert_array_equal(rec2.y, y)
    # 1-D signals are one channel; NaN in y is a missing measurement.
    y1 = np.array([1.0, np.nan, 3.0, 4.0])
    rec3 = bomhe.Record(t, t, y1)
    assert rec3.y.shape == (4, 1) and np.isnan(rec3.y[1, 0])


def test_estimate_matches_cli(leak_files, cli, tmp_path):
    out = tmp_path / "est.csv"
    cli("estimate", "--record", leak_files[0], "--model", leak_files[1], "--x0", "model", "-o", out)
    csv = read_csv(out)
    rec = bomhe.read_record(str(leak_files[0]))
    settings = bomhe.read_model(str(leak_files[1]))
    r = bomhe.estimate(rec, **settings)
    assert r.x_hat.shape == (91, 5)
    for i in range(5):
        np.testing.assert_array_equal(r.x_hat[:, i], csv["xhat%d" % (i + 1)])
    np.testing.assert_array_equal(r.window_cost, csv["window_cost"])
    assert r.total_cost == pytest.approx(r.window_cost.sum(), rel=1e-12)
    np.testing.assert_allclose(r.y_hat, r.x_hat @ settings["model"].C.T, rtol=0, atol=1e-12)
    assert len(r.windows) == 91 and r.windows[0].solver == "riccati" and r.summary.windows == 91
    # Per-solver counts by registry name, and the attributes of earlier versions read from them.
    assert r.summary.solver_windows["riccati"] == 91 and r.summary.solver_windows["cholmod"] == 0
    assert r.summary.riccati_windows == 91 and r.summary.cholmod_windows == 0 and r.summary.ipopt_windows == 0

    out_kf = tmp_path / "kf.csv"
    cli("estimate", "--record", leak_files[0], "--model", leak_files[1], "--method", "kf", "--x0", "model", "-o", out_kf)
    kf = bomhe.estimate(rec, **dict(settings, method="kf"))
    for i in range(5):
        np.testing.assert_array_equal(kf.x_hat[:, i], read_csv(out_kf)["xhat%d" % (i + 1)])

    # The CLI's default: x0 estimated for the record (x0="estimate"), MHE and KF alike.
    for method in ("mhe", "kf"):
        out_est = tmp_path / ("est_%s.csv" % method)
        cli("estimate", "--record", leak_files[0], "--model", leak_files[1], "--method", method, "-o", out_est)
        e = bomhe.estimate(rec, **dict(settings, method=method, x0="estimate"))
        for i in range(5):
            np.testing.assert_array_equal(e.x_hat[:, i], read_csv(out_est)["xhat%d" % (i + 1)])
    with pytest.raises(ValueError, match="x0"):
        bomhe.estimate(rec, **dict(settings, x0="guess"))


def test_mhe_equals_kalman_filter_with_its_covariance(leak_files):
    rec = bomhe.read_record(str(leak_files[0]))
    s = bomhe.read_model(str(leak_files[1]))
    mhe = bomhe.estimate(rec, **s)
    kf = bomhe.estimate(rec, **dict(s, method="kf"))
    np.testing.assert_allclose(mhe.x_hat, kf.x_hat, rtol=1e-8, atol=1e-8)  # SPEC §2
    np.testing.assert_allclose(mhe.x_variance, kf.x_variance, rtol=1e-10, atol=1e-12)
    assert (kf.x_variance > 0).all() and kf.x_variance[0, 0] < s["P0"][0, 0]


def test_online_step_equals_run(leak_files):
    rec = bomhe.read_record(str(leak_files[0]))
    s = bomhe.read_model(str(leak_files[1]))
    full = bomhe.estimate(rec, **s)
    mhe = bomhe.MovingHorizonEstimator(s["model"], horizon=s["horizon"], Q=s["Q"], R=s["R"], P0=s["P0"], x0=s["x0"])
    xs = np.array([mhe.step(rec.y[k]) for k in range(rec.samples)])
    np.testing.assert_array_equal(xs, full.x_hat)
    assert mhe.time == rec.samples
    np.testing.assert_array_equal(mhe.result().window_cost, full.window_cost)
    mhe.reset()
    np.testing.assert_array_equal(mhe.step(rec.y[0]), full.x_hat[0])


def test_linear_model_and_simulation_of_a_model():
    A = np.array([[0.9, 0.1], [0.0, 0.8]])
    B = np.array([[0.0], [1.0]])
    C = np.array([[1.0, 0.0]])
    m = bomhe.LinearModel(A, B, C)
    np.testing.assert_array_equal(m.A, A)
    np.testing.assert_array_equal(m.f([1.0, 2.0], [3.0]), A @ [1.0, 2.0] + B @ [3.0])
    u = np.sin(np.arange(31.0))[:, None]
    rec = bomhe.simulate(m, u=u, x0=[1.0, 0.0], seed=3)
    # Noise-free: the exact recursion.
    x = np.array([1.0, 0.0])
    for k in range(31):
        np.testing.assert_allclose(rec.x[k], x, rtol=0, atol=1e-12)
        x = A @ x + B @ u[k]
    noisy = bomhe.simulate(m, u=u, x0=[1.0, 0.0], Q=0.01, R=0.1, seed=3)
    again = bomhe.simulate(m, u=u, x0=[1.0, 0.0], Q=0.01, R=0.1, seed=3)
    np.testing.assert_array_equal(noisy.y, again.y)
    assert not np.array_equal(noisy.y, rec.y)


def test_model_file_round_trip_read_by_the_cli(leak_files, cli, tmp_path):
    s = bomhe.read_model(str(leak_files[1]))
    path = tmp_path / "m.json"
    bomhe.write_model(path, s["model"], s["Q"], s["R"], s["P0"], x0=s["x0"], horizon=7,
                      bounds=(-100.0, np.inf))
    back = bomhe.read_model(str(path))
    np.testing.assert_array_equal(back["model"].A, s["model"].A)
    np.testing.assert_array_equal(back["Q"], s["Q"])
    assert back["horizon"] == 7
    np.testing.assert_array_equal(back["bounds"]["x_lo"], np.full(5, -100.0))
    out = tmp_path / "e.csv"
    cli("estimate", "--record", leak_files[0], "--model", path, "--x0", "model", "-o", out)
    rec = bomhe.read_record(str(leak_files[0]))
    r = bomhe.estimate(rec, **back)
    np.testing.assert_array_equal(r.x_hat[:, 2], read_csv(out)["xhat3"])


SPEC = {"base": None, "free": "nonzeros_of_A", "bounds": [0, 5], "budget": 14, "initial_points": 10,
        "allow_unstable": True,
        "refine": True, "refine_evaluations": 30, "seed": 9, "mae_states": [3, 5]}


def spec_for(model_file):
    return dict(SPEC, base=str(model_file))


def test_learn_matches_cli(leak_files, cli, tmp_path):
    spec_file = tmp_path / "spec.json"
    spec_file.write_text(json.dumps(spec_for(leak_files[1])))
    cli("learn", "--record", leak_files[0], "--spec", spec_file, "-o", tmp_path / "cli.json", "--quiet")
    rec = bomhe.read_record(str(leak_files[0]))
    seen = []
    res = bomhe.learn(rec, spec_for(leak_files[1]), progress=seen.append)
    res.save(str(tmp_path / "py.json"))
    a = json.loads((tmp_path / "cli.json").read_text())
    b = json.loads((tmp_path / "py.json").read_text())
    assert a["final"]["theta"] == b["final"]["theta"] and a["final"]["value"] == b["final"]["value"]
    timings = ("seconds", "fit_seconds", "acquisition_seconds", "evaluation_seconds")
    assert {k: v for k, v in a["bo"].items() if k not in timings} == \
        {k: v for k, v in b["bo"].items() if k not in timings}
    assert [h["value"] for h in a["history"]] == [h["value"] for h in b["history"]]
    assert a["model"] == b["model"] and a["metrics"] == b["metrics"]
    assert len(seen) == len(a["history"]) and seen[0]["budget"] == 14
    assert res.theta_names[0] == "A(1,1)" and res.theta.shape == (9,)
    np.testing.assert_array_equal(res.model.A, np.array(a["model"]["A"]))
    # The same spec as a dict with the base model inline gives the same result.
    base = bomhe.read_model(str(leak_files[1]))
    inline = dict(SPEC, base=base["model"], Q=base["Q"], R=base["R"], P0=base["P0"])
    np.testing.assert_array_equal(bomhe.learn(rec, inline, progress=False).theta, res.theta)


def test_batch_fixes_the_result_and_threads_do_not(leak_files):
    """`batch` (proposals per BO iteration) and the seed fix the result; `threads` only the speed."""
    rec = bomhe.read_record(str(leak_files[0]))
    spec = spec_for(leak_files[1])

    def same(a, b):
        np.testing.assert_array_equal(a.theta, b.theta)
        np.testing.assert_array_equal(a.history["value"], b.history["value"])
        np.testing.assert_array_equal(a.estimates.x_hat, b.estimates.x_hat)

    one = bomhe.learn(rec, spec, progress=False)
    same(one, bomhe.learn(rec, spec, progress=False, threads=2))
    two = bomhe.learn(rec, dict(spec, batch=2), progress=False)
    same(two, bomhe.learn(rec, dict(spec, batch=2), progress=False, threads=2))
    same(two, bomhe.learn(rec, spec, progress=False, batch=2, threads=2))  # the override, as --batch
    assert not np.array_equal(one.history["value"], two.history["value"])
    with pytest.raises(ValueError, match="batch"):
        bomhe.learn(rec, dict(spec, batch=0), progress=False)


def test_keyboard_interrupt_then_resume_gives_the_uninterrupted_result(leak_files, tmp_path):
    rec = bomhe.read_record(str(leak_files[0]))
    spec = spec_for(leak_files[1])
    full = bomhe.learn(rec, spec, progress=False)
    ck = tmp_path / "run.jsonl"

    def interrupt_at_6(e):
        if e["iteration"] == 6:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        bomhe.learn(rec, spec, progress=interrupt_at_6, checkpoint=ck)
    assert len(ck.read_text().splitlines()) == 1 + 7  # header + the evaluations 0..6
    resumed = bomhe.learn(rec, spec, progress=False, checkpoint=ck, resume=True)
    np.testing.assert_array_equal(resumed.theta, full.theta)
    np.testing.assert_array_equal(resumed.history["value"], full.history["value"])

    # Interrupted in the refinement phase: the run stops at once and raises too.
    def interrupt_refining(e):
        if e["refinement"]:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        bomhe.learn(rec, spec, progress=interrupt_refining, checkpoint=tmp_path / "r2.jsonl")
    again = bomhe.learn(rec, spec, progress=False, checkpoint=tmp_path / "r2.jsonl", resume=True)
    np.testing.assert_array_equal(again.theta, full.theta)


def test_sigint_during_learn_raises_keyboard_interrupt(leak_files, tmp_path):
    import os
    import signal

    rec = bomhe.read_record(str(leak_files[0]))

    def send_sigint(e):
        if e["iteration"] == 3:
            os.kill(os.getpid(), signal.SIGINT)  # handled at the next check inside the learner

    with pytest.raises(KeyboardInterrupt):
        bomhe.learn(rec, spec_for(leak_files[1]), progress=send_sigint, checkpoint=tmp_path / "s.jsonl")
    assert len((tmp_path / "s.jsonl").read_text().splitlines()) >= 5


def test_progress_callback_error_propagates(leak_files):
    rec = bomhe.read_record(str(leak_files[0]))

    class Boom(Exception):
        pass

    def boom(e):
        raise Boom("from the callback")

    with pytest.raises(Boom, match="from the callback"):
        bomhe.learn(rec, spec_for(leak_files[1]), progress=boom)


def test_tqdm_progress_when_installed(leak_files, monkeypatch):
    import sys
    import types

    updates = []

    class FakeBar:
        def __init__(self, total, **kw):
            updates.append(("total", total))

        def update(self, n):
            updates.append(("update", n))

        def set_description(self, d):
            pass

        def set_postfix(self, **kw):
            pass

        def close(self):
            updates.append(("close",))

    monkeypatch.setitem(sys.modules, "tqdm", types.SimpleNamespace(tqdm=FakeBar))
    rec = bomhe.read_record(str(leak_files[0]))
    bomhe.learn(rec, dict(spec_for(leak_files[1]), refine=False))
    assert updates[0] == ("total", 14) and updates.count(("update", 1)) == 14 and updates[-1] == ("close",)
