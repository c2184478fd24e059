"""Shared fixtures: the built `bomhe` command (BOMHE_CLI_PATH), the source tree, seeded records."""
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

import bomhe

SOURCE_DIR = Path(os.environ.get("BOMHE_SOURCE_DIR", Path(__file__).resolve().parents[2]))
# Real data beside the checkout (CI: shared/ next to it; work trees: one level further up).
REAL_DATA = next((p for p in (SOURCE_DIR.parent / "shared" / "data" / "real",
                              SOURCE_DIR.parent.parent / "shared" / "data" / "real") if p.is_dir()),
                 SOURCE_DIR.parent / "shared" / "data" / "real")


def pytest_configure(config):
    config.addinivalue_line("markers", "accuracy: seeded comparisons on real records (ctest label accuracy)")


@pytest.fixture(scope="session")
def cli():
    path = os.environ.get("BOMHE_CLI_PATH")
    if not path or not os.path.exists(path):
        pytest.skip("BOMHE_CLI_PATH not set: the CLI comparisons need the built bomhe command")

    def run(*args, expect=0):
        p = subprocess.run([path, *map(str, args)], capture_output=True, text=True)
        assert p.returncode == expect, "bomhe %s: exit %d\n%s%s" % (args, p.returncode, p.stdout, p.stderr)
        return p

    return run


def read_csv(path):
    """A CSV with a header as a dict of float arrays (Python's own float parsing, independent of bomhe)."""
    with open(path) as f:
        names = f.readline().strip().split(",")
        rows = [[float(c) if c else float("nan") for c in line.strip().split(",")] for line in f if line.strip()]
    a = np.array(rows)
    return {n: a[:, i] for i, n in enumerate(names)}


@pytest.fixture(scope="session")
def leak_files(tmp_path_factory, cli):
    """A leak record and its true model file, written by the CLI."""
    d = tmp_path_factory.mktemp("leak")
    cli("simulate", "--system", "leak", "--seed", 7, "-o", d / "leak.csv", "--model-out", d / "leak.json")
    return d / "leak.csv", d / "leak.json"
