#!/usr/bin/env bash
# The README's main job: bootstrap .venv-<blender>, then import a nested sample, render it and export it back.
#
#   bash scripts/main_job.sh [--blender 5.3|5.0|4.5] [SAMPLE]      (or MTLX_BLENDER=4.5; default 5.3)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
blender_args=()
while [ $# -gt 0 ]; do
  case "$1" in
    --blender) [ $# -ge 2 ] || { echo "main_job.sh: --blender needs a version" >&2; exit 2; }
               blender_args=(--blender "$2"); shift 2 ;;
    --blender=*) blender_args=("$1"); shift ;;
    *) break ;;
  esac
done
venv="$(bash "$root/scripts/bootstrap.sh" ${blender_args[@]+"${blender_args[@]}"})"
cd "$root"
exec "$venv/bin/python" scripts/main_job.py "$@"
