#!/usr/bin/env bash
# Runs the default test suite (everything but tests marked slow).
# pytest exits 5 when it collects no tests (e.g. a -k filter that matches nothing):
# that is reported, not treated as a crash.
set -u
PY="${1:-.venv/bin/python}"
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
export MPLBACKEND=Agg
"$PY" -m pytest "${@:2}"
rc=$?
if [ "$rc" -eq 5 ]; then
  echo "pytest: no tests were collected (exit 5); nothing failed" >&2
  exit 0
fi
exit "$rc"
