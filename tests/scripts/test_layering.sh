#!/usr/bin/env bash
# Dependencies flow one way: models -> solvers -> engine -> io -> apps / python. A file may include
# only its own layer and the layers before it (apps and python never include each other); public
# headers never include Ipopt, CHOLMOD or NLopt.
set -euo pipefail
src=$1
cd "$src"
fail=0
check() {  # layer, forbidden pattern
  local layer=$1 pattern=$2
  local hits
  hits=$(grep -rnE "#include [\"<]($pattern)" "$layer" "include/bomhe/$layer" 2>/dev/null || true)
  if [ -n "$hits" ]; then echo "layering violation in $layer:"; echo "$hits"; fail=1; fi
}
check models  'bomhe/(solvers|engine)/|solvers/|engine/|io/|apps/|python/'
check solvers 'bomhe/engine/|engine/|io/|apps/|python/'
check engine  'io/|apps/|python/'
check io      'apps/|python/|support\.hpp|commands\.hpp|progress\.hpp'
check python  'apps/|support\.hpp|commands\.hpp|progress\.hpp|cmd_'
check apps    'python/|convert\.hpp|python_model\.hpp'
# The Python module compiles only its own sources (no file of apps/).
if grep -nE 'apps/' python/CMakeLists.txt; then echo "python/CMakeLists.txt compiles files of apps/"; fail=1; fi
hits=$(grep -rnE '#include [<"](coin/|Ip[A-Z]|suitesparse/|cholmod|nlopt)' include/bomhe || true)
if [ -n "$hits" ]; then echo "public headers include a third-party solver header:"; echo "$hits"; fail=1; fi
[ $fail -eq 0 ] && echo "layering: ok"
exit $fail
