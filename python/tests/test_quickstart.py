"""docs/examples/python_quickstart.py runs and writes its figure."""
import os
import subprocess
import sys

from conftest import SOURCE_DIR


def test_quickstart_runs(tmp_path):
    out = tmp_path / "fig.png"
    env = dict(os.environ, MPLBACKEND="Agg", MPLCONFIGDIR=str(tmp_path))
    p = subprocess.run([sys.executable, str(SOURCE_DIR / "docs" / "examples" / "python_quickstart.py"), str(out)],
                       capture_output=True, text=True, env=env, timeout=120)
    assert p.returncode == 0, p.stdout + p.stderr
    assert "MAE on x3, x5 (learned)" in p.stdout
    assert out.stat().st_size > 10000
