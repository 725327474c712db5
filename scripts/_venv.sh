# Sourced by scripts/demo and scripts/test: create or reuse the project's virtual environment.
# Idempotent: the install runs again only when requirements.lock or setup.py changes.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="${LIDARTUNE_VENV:-$ROOT/.venv}"
PYTHON="${PYTHON:-python3}"
KEY="$(cat "$ROOT/requirements.lock" "$ROOT/setup.py" "$ROOT/setup.cfg" | sha256sum | cut -c1-16)"
STAMP="$VENV/.lidartune-installed-$KEY"
if [ ! -f "$STAMP" ]; then
  echo "setting up $VENV (one time) ..."
  start=$(date +%s)
  "$PYTHON" -m venv "$VENV"
  "$VENV/bin/python" -m pip install -q --disable-pip-version-check --upgrade pip
  "$VENV/bin/python" -m pip install -q --disable-pip-version-check -r "$ROOT/requirements.lock"
  "$VENV/bin/python" -m pip install -q --disable-pip-version-check --no-deps -e "$ROOT"
  rm -f "$VENV"/.lidartune-installed-*
  touch "$STAMP"
  echo "set-up done in $(( $(date +%s) - start )) s"
fi
export PATH="$VENV/bin:$PATH"
cd "$ROOT"
