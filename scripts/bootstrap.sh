#!/usr/bin/env bash
# Create .venv-<blender> with the Python that Blender's bpy module is built for and install its pinned
# requirements; print the venv's path on stdout (everything else goes to stderr).
#
#   bash scripts/bootstrap.sh [--blender 5.3|5.0|4.5]      (or MTLX_BLENDER=4.5; default: 5.3)
#
# Each supported Blender has requirements/bpy-<version>.txt: its bpy pin, a "# python: X.Y" line naming the
# interpreter, and the shared pins of requirements/common.txt. The interpreter is looked for on PATH (pythonX.Y,
# python3, python), then in pyenv's versions ($(pyenv root)/versions/*, and ${PYENV_ROOT:-~/.pyenv}/versions/*
# also when pyenv itself is not on PATH). Idempotent: a stamp in the venv records what was installed, so a second
# run costs a hash. Bootstrapping the default version also makes .venv a link to its folder (the README's manual
# commands use .venv/bin/python); a real .venv folder left by an older layout is never touched.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
# The current release, on which the whole suite passes (README, supported versions); CI also runs tests/bpy on
# 5.0 and 4.5 LTS (.ci/run).
default_blender=5.3

say() { echo "bootstrap: $*" >&2; }
die() { say "$*"; exit 2; }

blender="${MTLX_BLENDER:-$default_blender}"
while [ $# -gt 0 ]; do
  case "$1" in
    --blender) [ $# -ge 2 ] || die "--blender needs a version"; blender="$2"; shift 2 ;;
    --blender=*) blender="${1#--blender=}"; shift ;;
    -h|--help) sed -n '2,12p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//' >&2; exit 0 ;;
    *) die "unknown argument '$1' (usage: bootstrap.sh [--blender VERSION])" ;;
  esac
done

supported() { (cd "$root/requirements" && ls bpy-*.txt 2>/dev/null | sed 's/^bpy-//; s/\.txt$//' | sort -rV | paste -sd' ' -); }
req="$root/requirements/bpy-$blender.txt"
[ -f "$req" ] || die "no Blender '$blender' here; supported: $(supported) (requirements/bpy-<version>.txt)"
want="$(sed -n 's/^# *python: *\([0-9][0-9.]*\) *$/\1/p' "$req" | head -n1)"
[ -n "$want" ] || die "$req has no '# python: X.Y' line"
bpy_pin="$(sed -n 's/^bpy==\([^ #]*\).*/\1/p' "$req" | head -n1)"
venv="$root/.venv-$blender"

# True when $1 is a CPython $want (with the GIL, as bpy needs) that can create a venv with pip.
fits() {
  "$1" - "$want" >/dev/null 2>&1 <<'PY'
import sys, sysconfig
want = tuple(int(x) for x in sys.argv[1].split("."))
import ensurepip, venv  # noqa: F401  (Debian splits these into pythonX.Y-venv)
ok = sys.version_info[:2] == want and sys.implementation.name == "cpython"
sys.exit(0 if ok and not sysconfig.get_config_var("Py_GIL_DISABLED") else 1)
PY
}

find_python() {
  local cand path roots=()
  for cand in "python$want" python3 python; do
    path="$(command -v "$cand" 2>/dev/null)" || continue
    if fits "$path"; then echo "$path"; return 0; fi
  done
  if command -v pyenv >/dev/null 2>&1; then roots+=("$(pyenv root 2>/dev/null)/versions"); fi
  roots+=("${PYENV_ROOT:-$HOME/.pyenv}/versions" "$HOME/.pyenv/versions")
  for cand in $(for r in "${roots[@]}"; do ls -d "$r"/"$want"* 2>/dev/null; done | sort -ruV); do
    if [ -x "$cand/bin/python$want" ] && fits "$cand/bin/python$want"; then echo "$cand/bin/python$want"; return 0; fi
  done
  return 1
}

if command -v flock >/dev/null 2>&1; then  # two bootstraps of one version at once: the second waits
  exec 9>"$venv.lock"
  flock 9
fi

if [ -x "$venv/bin/python" ]; then
  fits "$venv/bin/python" || die "$venv exists but its python is not a working Python $want; remove that folder and run again"
else
  py="$(find_python)" || die "Blender $blender's bpy==$bpy_pin needs Python $want, and none was found on PATH \
(python$want, python3, python) or in pyenv (\$(pyenv root)/versions, ~/.pyenv/versions). Install Python $want \
(e.g. 'pyenv install $want', or your system's python$want package with its venv module) and run again, or pick \
another Blender with --blender VERSION (supported: $(supported))."
  say "creating .venv-$blender with $py (Python $want, for bpy==$bpy_pin)"
  "$py" -m venv "$venv" >&2
fi

stamp="$venv/.requirements.sha256"
digest="$("$venv/bin/python" - "$req" "$root/requirements/common.txt" <<'PY'
import hashlib, sys
print(hashlib.sha256(b"".join(open(p, "rb").read() for p in sys.argv[1:])).hexdigest())
PY
)"
if [ ! -f "$stamp" ] || [ "$(cat "$stamp")" != "$digest" ]; then
  say "installing requirements/bpy-$blender.txt into .venv-$blender (bpy is a ~400 MB download the first time)"
  "$venv/bin/python" -m pip install --quiet --disable-pip-version-check -r "$req" >&2
  echo "$digest" > "$stamp"
fi

if [ "$blender" = "$default_blender" ]; then
  if [ -L "$root/.venv" ] || [ ! -e "$root/.venv" ]; then
    [ "$(readlink "$root/.venv" 2>/dev/null)" = ".venv-$blender" ] || ln -sfn ".venv-$blender" "$root/.venv"
  else
    say "note: .venv is a folder from the older layout, left as it is; remove it to make .venv a link to .venv-$blender"
  fi
fi
echo "$venv"
