#!/usr/bin/env bash
# The README's test command: bootstrap .venv-<blender>, lint, then run the suite against that bpy.
#
#   bash scripts/test.sh [--blender 5.3|5.0|4.5] [PYTEST ARGS...]      (or MTLX_BLENDER=4.5; default 5.3)
#
# The --blender option must come first; everything after it goes to pytest (default: the whole suite).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
blender_args=()
while [ $# -gt 0 ]; do
  case "$1" in
    --blender) [ $# -ge 2 ] || { echo "test.sh: --blender needs a version" >&2; exit 2; }
               blender_args=(--blender "$2"); shift 2 ;;
    --blender=*) blender_args=("$1"); shift ;;
    *) break ;;
  esac
done
venv="$(bash "$root/scripts/bootstrap.sh" ${blender_args[@]+"${blender_args[@]}"})"
cd "$root"
"$venv/bin/python" -m ruff check .
# pytest exits 5 when it collects nothing; that is a failure here like any other non-zero code.
exec "$venv/bin/python" -m pytest "$@"
