#!/usr/bin/env bash
# The user guide's option lists (docs/user-guide.md) are the binary's own `--help`, verbatim: each
# fenced block holding "Usage: bomhe <sub>" must equal `bomhe <sub> --help`, so they cannot drift.
# To update them after changing an option: scripts/update-docs-options.sh.
set -euo pipefail
src=$1 bin=$2
cli="$bin/apps/bomhe"
[ -x "$cli" ] || { echo "SKIP: $cli not built"; exit 0; }
guide="$src/docs/user-guide.md"
status=0
# Every subcommand `bomhe --help` lists.
mapfile -t subs < <("$cli" --help | awk '/^Subcommands:/ { on = 1; next } on && NF { print $1 }')
[ ${#subs[@]} -gt 0 ] || { echo "FAIL: 'bomhe --help' lists no subcommand"; exit 1; }
for sub in "${subs[@]}"; do
  # The fenced block (between ``` lines) that contains the usage line of this subcommand.
  block=$(awk -v u="Usage: bomhe $sub " '
    /^```/ { if (inblock) { if (found) { printf "%s", buf; exit } inblock = 0; buf = ""; found = 0 } else inblock = 1; next }
    inblock { buf = buf $0 "\n"; if (index($0, u) == 1) found = 1 }' "$guide")
  if [ -z "$block" ]; then
    echo "FAIL: docs/user-guide.md has no option list for 'bomhe $sub' (a block with 'Usage: bomhe $sub')"
    status=1
    continue
  fi
  if ! diff <(printf '%s\n' "$block") <("$cli" "$sub" --help | sed -e '${/^$/d}') > /tmp/docs_options.$$.diff; then
    echo "FAIL: the guide's option list of 'bomhe $sub' differs from 'bomhe $sub --help' (< guide, > binary):"
    cat /tmp/docs_options.$$.diff
    status=1
  fi
  rm -f /tmp/docs_options.$$.diff
done
[ "$status" -eq 0 ] && echo "docs options: the guide matches --help for every subcommand"
exit "$status"
