# Sourced by scripts/run, scripts/test and scripts/bench: create or reuse a virtual environment and
# install exactly the lock file into it (pip --require-hashes: every package pinned and hashed),
# then bushing-pin itself (editable, no dependency resolution, the locked build backend).
#   LOCK=requirements.lock (default) | requirements-bench.lock      VENV=.venv (default)
#   LATEST=1: no lock, the newest releases pyproject.toml admits, in .venv-latest (scripts/test --latest)
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
PY="${PYTHON:-python3}"
LOCK="${LOCK:-requirements.lock}"
if [ "${LATEST:-0}" = "1" ]; then
  VENV="${VENV:-$ROOT/.venv-latest}"
else
  VENV="${VENV:-$ROOT/.venv}"
fi
if [ ! -x "$VENV/bin/python" ]; then
  echo "scripts: creating virtual environment in $VENV" >&2
  "$PY" -m venv "$VENV"
fi
PIP=("$VENV/bin/python" -m pip --disable-pip-version-check)
STAMP="$VENV/.bushing-pin-installed"
if [ "${LATEST:-0}" = "1" ]; then
  WANT="latest $(date -u +%Y-%m-%d) $(sha256sum "$ROOT/pyproject.toml" | cut -d' ' -f1)"
else
  WANT="$(cat "$ROOT/pyproject.toml" "$ROOT/$LOCK" | sha256sum | cut -d' ' -f1)"
fi
if [ ! -f "$STAMP" ] || [ "$(cat "$STAMP")" != "$WANT" ] || ! "$VENV/bin/python" -c "import bushing_pin" 2>/dev/null; then
  if [ "${LATEST:-0}" = "1" ]; then
    echo "scripts: installing the newest releases pyproject.toml admits into $VENV (no lock)" >&2
    "${PIP[@]}" install --quiet --upgrade --upgrade-strategy eager -e "$ROOT[test,docs,cluster]" >&2
  else
    echo "scripts: installing $LOCK into $VENV" >&2
    "${PIP[@]}" install --quiet --require-hashes --no-deps -r "$ROOT/$LOCK" >&2
    "${PIP[@]}" install --quiet --no-deps --no-build-isolation -e "$ROOT" >&2
    "${PIP[@]}" check >&2 || { echo "scripts: $LOCK is inconsistent; run scripts/lock" >&2; exit 1; }
  fi
  echo "$WANT" > "$STAMP"
fi
export PATH="$VENV/bin:$PATH"
