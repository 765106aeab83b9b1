#!/usr/bin/env bash
# Refresh constraints.txt, the versions this commit is tested with, on purpose:
# install the newest versions pip resolves within pyproject.toml's bounds into a fresh
# virtualenv, run the test suite there, and write the lock only if every test passes.
#
#     bash scripts/refresh_lock.sh            # uses python3; PYTHON=python3.12 to pick another
#
# Review the diff of constraints.txt and commit it with the code it was tested with.
set -euo pipefail
cd "$(dirname "$0")/.."
python="${PYTHON:-python3}"
venv="$(mktemp -d -t gist-sim-lock.XXXXXX)"
trap 'rm -rf "$venv"' EXIT

"$python" -m venv "$venv"
"$venv/bin/python" -m pip install -q --upgrade pip
"$venv/bin/python" -m pip install -q -e '.[test,sweep]'
"$venv/bin/python" -m pytest -q -p no:cacheprovider

{
    echo "# The versions gist-sim was last tested with (pip constraints; pyproject.toml keeps the lower bounds)."
    echo "# $("$venv/bin/python" -c 'import platform, sys; print(f"CPython {platform.python_version()} on {sys.platform} {platform.machine()}")'), $(date -u +%Y-%m-%d)."
    echo "# Refresh on purpose with: bash scripts/refresh_lock.sh"
    "$venv/bin/python" -m pip freeze --exclude-editable | LC_ALL=C sort -f
} > constraints.txt.new
mv constraints.txt.new constraints.txt
echo "wrote constraints.txt ($(grep -vc '^#' constraints.txt) packages); review: git diff constraints.txt"
