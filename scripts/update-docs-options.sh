#!/usr/bin/env bash
# Rewrites the option lists of docs/user-guide.md from the built binary's `--help` (the blocks that
# tests/scripts/test_docs_options.sh checks): scripts/update-docs-options.sh [build/release]
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cli="${1:-$root/build/release}/apps/bomhe"
/usr/bin/python3 - "$cli" "$root/docs/user-guide.md" <<'PY'
import subprocess, sys
cli, guide = sys.argv[1], sys.argv[2]
lines = open(guide).read().split("\n")
out, i = [], 0
while i < len(lines):
    out.append(lines[i])
    if lines[i].startswith("```"):
        j = i + 1
        while j < len(lines) and not lines[j].startswith("```"):
            j += 1
        block = lines[i + 1:j]
        sub = next((l.split()[2] for l in block if l.startswith("Usage: bomhe ")), None)
        if sub is not None and lines[i] == "```":
            help_text = subprocess.run([cli, sub, "--help"], capture_output=True, text=True, check=True).stdout
            out.extend(help_text.rstrip("\n").split("\n"))
        else:
            out.extend(block)
        if j < len(lines):
            out.append(lines[j])
        i = j + 1
        continue
    i += 1
open(guide, "w").write("\n".join(out))
PY
