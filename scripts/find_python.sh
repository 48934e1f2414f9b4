#!/usr/bin/env bash
# Prints the path of a working interpreter for NAME (e.g. python3.12): NAME itself when it
# runs, otherwise a pyenv installation's bin/NAME (pyenv's shims only run the versions that
# are selected, so python3.12 may be installed but not on the PATH). Exits 1 if none runs.
set -u
name="${1:?usage: find_python.sh python3.X}"
if command -v "$name" >/dev/null 2>&1 && "$name" -c 'import sys' >/dev/null 2>&1; then
  command -v "$name"
  exit 0
fi
root="${PYENV_ROOT:-$HOME/.pyenv}"
for cand in "$root"/versions/*/bin/"$name"; do
  if [ -x "$cand" ] && "$cand" -c 'import sys' >/dev/null 2>&1; then
    echo "$cand"
    exit 0
  fi
done
echo "find_python.sh: no working $name (not on the PATH, not under $root/versions)" >&2
exit 1
