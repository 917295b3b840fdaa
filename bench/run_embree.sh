#!/usr/bin/env bash
# Ray-traced AO, obscura against Intel Embree in the same run (issue 3): installs embreex into a
# private venv under target/, builds obscura in release mode, then runs bench/embree_compare.py,
# which prints a Markdown table and writes target/embree-compare.json.
#
# Usage: bench/run_embree.sh [embree_compare.py options...]   (e.g. --only cow,suzanne --repeats 1)
# Environment: PYTHON (default python3) creates the venv.
set -euo pipefail
cd "$(dirname "$0")/.."

venv=target/embree-venv
if [ ! -x "$venv/bin/python" ]; then
    "${PYTHON:-python3}" -m venv "$venv"
fi
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check embreex numpy

cargo build --release --quiet

exec "$venv/bin/python" bench/embree_compare.py "$@"
