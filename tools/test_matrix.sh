#!/usr/bin/env bash
# The suite on every other supported Blender, each in its own virtual environment:
# bpy 4.2 LTS and 4.5 LTS (Python 3.11) and the newest 5.x (Python 3.13, from pyenv).
# (5.0, the main one, is `make test` in .venv.)
set -euo pipefail
cd "$(dirname "$0")/.."
# An interpreter that runs: on PATH, or any pyenv version of it (a pyenv shim on PATH
# refuses to run a version that is not selected for the current folder).
find_python() {
  local candidate
  for candidate in "$1" "$(pyenv root 2>/dev/null)"/versions/"${1#python}"*/bin/"$1"; do
    if "$candidate" -c 'import sys' >/dev/null 2>&1; then
      echo "$candidate"
      return 0
    fi
  done
  return 1
}

for spec in "4.2 python3.11" "4.5 python3.11" "5.3 python3.13"; do
  set -- $spec
  version=$1 venv=.venv-bpy$1 pins=requirements/bpy-$1.txt
  if ! python=$(find_python "$2"); then
    echo "bpy $version needs $2, which is not installed (pyenv install ${2#python})" >&2
    exit 1
  fi
  if [ ! -f "$venv/.installed" ] || [ "$pins" -nt "$venv/.installed" ]; then
    rm -rf "$venv"
    "$python" -m venv "$venv"
    "$venv/bin/pip" install --quiet --disable-pip-version-check -r "$pins"
    touch "$venv/.installed"
  fi
  echo "== bpy $version ($("$venv/bin/python" -c 'import bpy; print(bpy.app.version_string)'), $("$venv/bin/python" --version))"
  "$venv/bin/python" -m pytest -p no:cacheprovider  # pyproject adds -q
done
