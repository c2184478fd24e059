#!/usr/bin/env bash
# docs/design.md describes the code as it is: every source file of the library, the file formats,
# the command and the Python module must be named there (by its path below its layer folder, with
# or without the extension; a .hpp/.cpp pair may be named once as "name.hpp/.cpp").
set -euo pipefail
src=$1
cd "$src"
doc=docs/design.md
missing=()
while IFS= read -r f; do
  rel=${f#*/}                           # below the layer folder: window/qp_interior_point.cpp
  [[ $f == include/bomhe/* ]] && rel=${f#include/bomhe/*/}
  [[ $f == python/src/* ]] && rel=${f#python/src/}
  [[ $f == python/bomhe/* ]] && rel=${f#python/}
  stem=${rel%.*}
  grep -qF -- "$stem" "$doc" || missing+=("$f")
done < <(git ls-files 'models/*.cpp' 'solvers/*.cpp' 'solvers/*.hpp' 'engine/*.cpp' 'engine/*.hpp' 'io/*.cpp' 'io/*.hpp' \
           'apps/*.cpp' 'apps/*.hpp' 'python/src/*' 'python/bomhe/*.py' 'include/bomhe/*.hpp' 2>/dev/null)
if [ ${#missing[@]} -gt 0 ]; then
  echo "FAIL: docs/design.md does not name these files:"
  printf '  %s\n' "${missing[@]}"
  exit 1
fi
echo "design doc: every source file is named"
