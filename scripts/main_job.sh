#!/usr/bin/env bash
# The README's main job: bootstrap .venv, then import a nested sample, render it and export it back.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$root/scripts/bootstrap.sh"
cd "$root"
exec .venv/bin/python scripts/main_job.py "$@"
