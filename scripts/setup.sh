#!/usr/bin/env bash
# Idempotent setup: the .venv with every pinned dependency, the wheel mends of
# docs/design.md §2.1, then a colcon build of ros_ws. Safe to run again; with nothing
# changed it only re-checks stamps and lets colcon find nothing to do.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
venv="$root/.venv"
python="${PYTHON:-python3.11}"

if ! command -v "$python" >/dev/null 2>&1; then
  echo "setup: $python not found; set PYTHON to a Python 3.11 interpreter" >&2
  exit 1
fi
if [ ! -x "$venv/bin/python" ]; then
  echo "setup: creating $venv with $("$python" --version)"
  "$python" -m venv "$venv"
fi

stamp="$venv/.requirements.sha256"
want="$(sha256sum "$root/requirements.txt" | cut -d' ' -f1)"
if [ "$(cat "$stamp" 2>/dev/null)" != "$want" ]; then
  echo "setup: installing the pinned requirements (a few minutes on a fresh machine)"
  # The machine's pip configuration may add local indexes; their "ignored" notes are noise.
  # requirements.txt is the whole closure (a test compares it with pip freeze), so --no-deps
  # installs exactly it: colcon-core lists test-rerun and test-repeat plugins the suite must not have
  # (a venv of an earlier setup may still hold the repeat plugin: it goes too).
  "$venv/bin/python" -m pip install --disable-pip-version-check --no-deps -q -r "$root/requirements.txt" 2>&1 \
    | { grep -v 'is ignored: it is neither a file nor a directory' || true; }
  "$venv/bin/python" -m pip uninstall --disable-pip-version-check -y -q pytest-repeat pytest-rerunfailures flaky 2>&1 \
    | { grep -v -e 'is ignored: it is neither a file nor a directory' -e 'Skipping' || true; }
  "$venv/bin/python" "$root/scripts/mend_wheels.py" "$venv"
  echo "$want" > "$stamp"
else
  echo "setup: pinned requirements already installed"
fi

"$root/scripts/build.sh"
