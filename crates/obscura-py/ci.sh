#!/usr/bin/env bash
# CI for the Python package and the Blender add-on, on a fresh machine with a Rust toolchain
# and CPython 3.11: builds the CLI (the bit-identity tests run it), creates a fresh venv,
# pip-installs the package from source (`pip install ./crates/obscura-py`) with the test
# dependencies (pytest, trimesh, bpy==5.0.1 for Blender as a Python module: cp311 only),
# builds the Blender extension zip and runs the pytest suites of both (the zip's install into
# Blender included). pytest exits non-zero when any test fails or when it collects none
# (exit 5), and so does this script. With --setup it only builds and installs (for .ci/run,
# which then runs pytest itself).
set -euo pipefail
cd "$(dirname "$0")/../.."
py="${OBSCURA_PYTHON:-python3.11}"
if ! command -v "$py" >/dev/null; then
  echo "ci.sh: $py not found: bpy 5.0.1 needs CPython 3.11 (set OBSCURA_PYTHON)" >&2
  exit 1
fi
venv="target/py-ci/venv"
start=$SECONDS
rm -rf "$venv"
"$py" -m venv "$venv"
nice -n 10 cargo build --release -p obscura-cli
nice -n 10 "$venv/bin/pip" install --quiet ./crates/obscura-py pytest trimesh bpy==5.0.1 "dask[distributed]" ray
"$venv/bin/python" -c "import obscura; print('obscura', obscura.__version__, obscura.DEFAULTS)"
PYTHON="$PWD/$venv/bin/python" integrations/blender/build.sh target/py-ci/blender
built=$SECONDS
echo "ci.sh: build, install and zip $((built - start)) s"
# `--setup`: stop here; .ci/run runs the pytest line itself (the same as below).
if [[ "${1:-}" == "--setup" ]]; then
  exit 0
fi
# Outside the repository root, so that `import obscura` is the installed package.
(cd target/py-ci && OBSCURA_CLI="$PWD/../release/obscura" \
  OBSCURA_BLENDER_ZIP="$PWD/blender/obscura_ao.zip" \
  "$PWD/venv/bin/python" -m pytest -q -p no:cacheprovider \
  ../../crates/obscura-py/tests ../../integrations/blender/tests)
echo "ci.sh: tests $((SECONDS - built)) s"
