#!/usr/bin/env bash
# `cmake --install` into a temporary prefix puts the Python package where that prefix's interpreter
# looks (BOMHE_PYTHON_INSTALL_DIR, from Python's sysconfig); it imports from there, not from the build.
set -euo pipefail
src=$1 bin=$2
reldir=$(sed -n 's/^BOMHE_PYTHON_INSTALL_DIR:STRING=//p' "$bin/CMakeCache.txt")
if [ ! -f "$bin/python/bomhe/__init__.py" ] || [ -z "$reldir" ]; then
  echo "python install: skipped (the Python module is not built in this tree)"
  exit 0
fi
python=$(sed -n 's/^Python_EXECUTABLE:[A-Z]*=//p' "$bin/CMakeCache.txt")
python=${python:-/usr/bin/python3}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
cmake --install "$bin" --prefix "$tmp/prefix" >/dev/null
test -f "$tmp/prefix/$reldir/bomhe/__init__.py"
cd "$tmp"
version=$(env -u PYTHONPATH PYTHONPATH="$tmp/prefix/$reldir" "$python" -c "import bomhe; print(bomhe.__version__)")
where=$(PYTHONPATH="$tmp/prefix/$reldir" "$python" -c "import bomhe; print(bomhe.__file__)")
case "$where" in "$tmp/prefix/"*) ;; *) echo "imported from $where, not the install" >&2; exit 1 ;; esac
expected=$(sed -n 's/^CMAKE_PROJECT_VERSION:STATIC=//p' "$bin/CMakeCache.txt")
[ "$version" = "$expected" ] || { echo "version $version, expected $expected" >&2; exit 1; }
PYTHONPATH="$tmp/prefix/$reldir" "$python" -c "
import numpy as np, bomhe
r = bomhe.simulate('leak', seed=1)
s = bomhe.reference_system('leak')
e = bomhe.estimate(r, s['model'], Q=s['Q'], R=s['R'], P0=s['P0'])
assert e.x_hat.shape == (91, 5)"
echo "python install ($reldir): bomhe $version ok"
