#!/usr/bin/env bash
# obscura's ray tracer against native Intel Embree (C++, Debian's libembree-dev, Embree 3):
# compiles bench/native/embree_ao.cpp into target/native/, builds obscura in release mode, then
# runs bench/native/compare.py (alternating timed runs, RMSE against data/reference/, a Markdown
# table on stdout, every measurement in target/native-compare.json).
#
# Usage: bench/native/run.sh [compare.py options...]   (e.g. --only cow,suzanne --repeats 1)
#        bench/native/run.sh --help                      (compare.py's options)
# Installs nothing. Needs: g++, the Embree 3 headers and library (apt-get install -y
# libembree-dev), Python 3 with NumPy (apt-get install -y python3-numpy, or PYTHON=...).
# Environment: CXX (default g++), CXXFLAGS_EXTRA (more compiler flags; forces a rebuild),
# PYTHON (default: the first of python3, /usr/bin/python3 that imports numpy), CARGO_TARGET_DIR
# (where cargo puts obscura; default target).
set -euo pipefail
cd "$(dirname "$0")/../.."

cxx=${CXX:-g++}
if ! echo '#include <embree3/rtcore.h>' | "$cxx" -x c++ -fsyntax-only - 2>/dev/null; then
    echo "run.sh: embree3/rtcore.h not found; install Embree 3 with: apt-get install -y libembree-dev" >&2
    exit 1
fi

python=${PYTHON:-}
if [ -z "$python" ]; then
    for p in python3 /usr/bin/python3; do
        if command -v "$p" >/dev/null && "$p" -c 'import numpy' 2>/dev/null; then
            python=$p
            break
        fi
    done
fi
if [ -z "$python" ] || ! "$python" -c 'import numpy' 2>/dev/null; then
    echo "run.sh: no Python with NumPy found; install it with: apt-get install -y python3-numpy (or set PYTHON)" >&2
    exit 1
fi

mkdir -p target/native
# Compiled again only when the source is newer than the binary (or CXXFLAGS_EXTRA is set).
# -ffp-contract=off: no fused multiply-adds, so the direction arithmetic rounds as obscura's does.
if [ ! -x target/native/embree_ao ] || [ bench/native/embree_ao.cpp -nt target/native/embree_ao ] \
    || [ -n "${CXXFLAGS_EXTRA:-}" ]; then
    # shellcheck disable=SC2086
    "$cxx" -O3 -march=native -std=c++17 -pthread -ffp-contract=off -Wall -Wextra ${CXXFLAGS_EXTRA:-} \
        bench/native/embree_ao.cpp -o target/native/embree_ao -lembree3
fi

cargo build --release --quiet -p obscura-cli

exec "$python" bench/native/compare.py --native target/native/embree_ao \
    --obscura "${CARGO_TARGET_DIR:-target}/release/obscura" "$@"
