#!/usr/bin/env bash
# Runs the linter (ruff, configured in pyproject.toml) and the default test suite (everything
# but tests marked slow). Both always run; the exit status fails if either failed.
# pytest exits 5 when it collects no tests (e.g. a -k filter that matches nothing):
# that is reported, not treated as a crash.
set -u
PY="${1:-.venv/bin/python}"
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
export MPLBACKEND=Agg
lint=0
if "$PY" -m ruff check .; then
  echo "ruff: clean"
else
  echo "ruff: lint errors above (many fix with: $PY -m ruff check --fix .)" >&2
  lint=1
fi
"$PY" -m pytest "${@:2}"
rc=$?
if [ "$rc" -eq 5 ]; then
  echo "pytest: no tests were collected (exit 5); nothing failed" >&2
  rc=0
fi
if [ "$rc" -eq 0 ] && [ "$lint" -ne 0 ]; then
  rc=1
fi
exit "$rc"
