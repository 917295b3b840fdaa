#!/usr/bin/env bash
# Ray-traced AO, obscura against Intel Embree in the same run: installs embreex into a private
# venv under target/, builds obscura in release mode, then runs bench/embree_compare.py (trace
# times; writes target/embree-compare.json) or, with --whole-job first,
# bench/whole_job.py (whole processes; writes target/whole-job.json). Both print a
# Markdown report.
#
# Usage: bench/run_embree.sh [embree_compare.py options...]   (e.g. --only cow,suzanne --repeats 1)
#        bench/run_embree.sh --whole-job [whole_job.py options...]
# Environment: PYTHON (default python3) creates the venv.
set -euo pipefail
cd "$(dirname "$0")/.."

venv=target/embree-venv
if [ ! -x "$venv/bin/python" ]; then
    "${PYTHON:-python3}" -m venv "$venv"
fi
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check embreex numpy

cargo build --release --quiet

script=bench/embree_compare.py
if [ "${1:-}" = --whole-job ]; then
    script=bench/whole_job.py
    shift
fi
exec "$venv/bin/python" "$script" "$@"
