"""MATLAB records from other writers: scipy.io.savemat (v5, plain and compressed) and h5py (v7.3:
datasets without a MATLAB_class, or with a NUL-padded one). A file cut anywhere, or claiming more
than it holds, is a ValueError naming the file, one line, with HDF5's own error stack silenced —
never a partial or garbage record."""
import numpy as np
import pytest
import scipy.io

import bomhe

h5py = pytest.importorskip("h5py")

T = 64
RNG = np.random.default_rng(7)
U = RNG.normal(size=(T, 2))
Y = RNG.normal(size=(T, 1))


@pytest.mark.parametrize("compressed", [False, True])
def test_scipy_v5_files_read_exactly(tmp_path, compressed):
    path = tmp_path / "d.mat"
    scipy.io.savemat(path, {"u": U, "y": Y, "data": np.hstack([U, Y]), "yi": (100 * Y).astype(np.int16)},
                     do_compression=compressed)
    r = bomhe.Record.from_mat(path, "u=u,y=y")
    np.testing.assert_array_equal(r.u, U)
    np.testing.assert_array_equal(r.y, Y)
    cols = bomhe.Record.from_mat(path, "u=data:1-2,y=data:3")  # columns of one matrix
    np.testing.assert_array_equal(cols.u, U)
    np.testing.assert_array_equal(cols.y, Y)
    np.testing.assert_array_equal(bomhe.Record.from_mat(path, "y=yi").y, (100 * Y).astype(np.int16))


@pytest.mark.parametrize("compressed", [False, True])
def test_a_cut_v5_file_is_refused_wherever_it_is_cut(tmp_path, compressed):
    path = tmp_path / "d.mat"
    scipy.io.savemat(path, {"u": U, "y": Y}, do_compression=compressed)
    data = path.read_bytes()
    cut = tmp_path / "cut.mat"
    for n in range(0, len(data), 13):
        cut.write_bytes(data[:n])
        with pytest.raises(ValueError, match=r"^.*cut\.mat: ") as e:
            bomhe.Record.from_mat(cut, "u=u,y=y")
        assert "\n" not in str(e.value)


def test_h5py_files_are_read(tmp_path):
    plain = tmp_path / "plain.mat"
    with h5py.File(plain, "w") as f:  # NumPy's layout, no MATLAB_class: samples x channels as stored
        f["u"] = U
        f["y"] = Y[:, 0]
    r = bomhe.Record.from_mat(plain, "u=u,y=y")
    np.testing.assert_array_equal(r.u, U)
    np.testing.assert_array_equal(r.y, Y)
    classed = tmp_path / "classed.mat"
    with h5py.File(classed, "w") as f:  # MATLAB's layout (the transpose) and a NUL-padded class string
        for name, value in (("u", U), ("y", Y)):
            d = f.create_dataset(name, data=value.T)
            d.attrs["MATLAB_class"] = np.bytes_("double")
    r = bomhe.Record.from_mat(classed, "u=u,y=y")
    np.testing.assert_array_equal(r.u, U)
    np.testing.assert_array_equal(r.y, Y)


def test_hostile_h5py_files_are_refused_in_one_line(tmp_path, capfd):
    huge = tmp_path / "huge.mat"
    with h5py.File(huge, "w") as f:
        f.create_dataset("y", shape=(2**31 - 1,), dtype="f8")  # declared, never stored
    with pytest.raises(ValueError, match=r"huge\.mat: field 'y': truncated or corrupt: declares 17179869176 bytes"):
        bomhe.Record.from_mat(huge, "y=y")
    odd = tmp_path / "odd.mat"
    with h5py.File(odd, "w") as f:
        f["c"] = np.ones(4) * (1 + 2j)
        f["s"] = np.bytes_("text")
        f.create_group("g")["a"] = 1.0
        f["cube"] = np.ones((2, 2, 2))
    for name, message in (("c", "complex values"), ("s", "not a numeric array"), ("g", "not a numeric array"),
                          ("cube", "has 3 dimensions"), ("none", "no such variable")):
        with pytest.raises(ValueError, match="odd.mat: field '%s': %s" % (name, message)):
            bomhe.Record.from_mat(odd, "y=" + name)
    plain = tmp_path / "plain.mat"
    with h5py.File(plain, "w") as f:
        f["y"] = Y
    data = plain.read_bytes()
    cut = tmp_path / "cut.mat"
    for fraction in (0.3, 0.6, 0.9, 0.99):
        cut.write_bytes(data[: int(fraction * len(data))])
        with pytest.raises(ValueError, match=r"cut\.mat: ") as e:
            bomhe.Record.from_mat(cut, "y=y")
        assert "\n" not in str(e.value)
    assert "HDF5-DIAG" not in capfd.readouterr().err  # HDF5's own error stack stays silent
