"""MATLAB records: the Cascaded Tanks original .mat reads to exactly the numbers of its full-precision CSV
conversion (cascaded_tanks_est/val.csv; the ORIGINAL .csv is the benchmark's own, rounded to 4 decimals), and
the CLI's `--record x.mat --columns ...` estimates what Python estimates from the same record."""
import numpy as np
import pytest

import bomhe
from conftest import REAL_DATA, read_csv

MAT = REAL_DATA / "cascaded_tanks_dataBenchmark_ORIGINAL.mat"
CSV = REAL_DATA / "cascaded_tanks_dataBenchmark_ORIGINAL.csv"
EST, VAL = REAL_DATA / "cascaded_tanks_est.csv", REAL_DATA / "cascaded_tanks_val.csv"

pytestmark = pytest.mark.skipif(not MAT.exists() or not CSV.exists(), reason="shared/data/real is absent")


def test_cascaded_tanks_mat_equals_csv():
    est = bomhe.Record.from_mat(MAT, "u=uEst,y=yEst")
    val = bomhe.Record.from_mat(MAT, {"u": "uVal", "y": "yVal"})
    assert est.samples == val.samples == 1024
    for rec, path in ((est, EST), (val, VAL)):
        csv = read_csv(path)  # 17 significant digits: round-trips exactly
        np.testing.assert_array_equal(rec.u[:, 0], csv["u_V"])
        np.testing.assert_array_equal(rec.y[:, 0], csv["y_V"])
    rounded = read_csv(CSV)
    for name, a in (("uEst", est.u), ("yEst", est.y), ("uVal", val.u), ("yVal", val.y)):
        np.testing.assert_allclose(a[:, 0], rounded[name], rtol=0, atol=5e-5 + 1e-12)  # 4 decimals
    np.testing.assert_array_equal(est.t, np.arange(1024.0))
    both = bomhe.Record.from_mat(MAT, "u=uEst,u=uVal,y=yEst")
    assert both.u.shape == (1024, 2)
    # The benchmark's sample time (4 s), as iddata's Ts.
    timed = bomhe.Record.from_mat(MAT, "u=uEst,y=yEst", Ts=4.0)
    np.testing.assert_array_equal(timed.t, 4.0 * np.arange(1024.0))
    np.testing.assert_array_equal(timed.y, est.y)
    np.testing.assert_array_equal(timed.u, est.u)
    for bad in (0.0, -1.0, float("nan"), "x"):
        with pytest.raises(ValueError, match="Ts"):
            bomhe.Record.from_mat(MAT, "u=uEst,y=yEst", Ts=bad)


def test_mat_errors_name_the_variable():
    with pytest.raises(ValueError, match="field 'nope': no such variable"):
        bomhe.Record.from_mat(MAT, "u=uEst,y=nope")
    with pytest.raises(ValueError, match="columns: unknown role \"q\""):
        bomhe.Record.from_mat(MAT, "q=uEst,y=yEst")
    with pytest.raises(ValueError, match="no variable y"):
        bomhe.Record.from_mat(MAT)


def test_cli_estimate_from_mat(cli, tmp_path):
    rec = bomhe.Record.from_mat(MAT, "u=uEst,y=yEst")
    model = bomhe.LinearModel([[0.95]], [[0.1]], [[1.0]])
    bomhe.write_model(tmp_path / "m.json", model, Q=0.01, R=0.1, P0=10.0, x0=[5.0], horizon=10)
    cli("estimate", "--record", MAT, "--columns", "u=uEst,y=yEst", "--x0", "model", "--model", tmp_path / "m.json",
        "-o", tmp_path / "e.csv")
    r = bomhe.estimate(rec, **bomhe.read_model(str(tmp_path / "m.json")))
    np.testing.assert_array_equal(r.x_hat[:, 0], read_csv(tmp_path / "e.csv")["xhat1"])
