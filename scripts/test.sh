#!/usr/bin/env bash
# The README's test command: bootstrap .venv, lint, then run the whole suite. Extra arguments go to pytest.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$root/scripts/bootstrap.sh"
cd "$root"
.venv/bin/python -m ruff check .
# pytest exits 5 when it collects nothing; that is a failure here like any other non-zero code.
exec .venv/bin/python -m pytest "$@"
