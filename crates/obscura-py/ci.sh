#!/usr/bin/env bash
# CI for the Python package and the Blender add-on, on a fresh machine with a Rust toolchain
# and CPython 3.11. In steps, each of which can run alone:
#   ci.sh --deps    a fresh venv (target/py-ci/venv) with the test dependencies: numpy, pytest,
#                   trimesh, bpy==5.0.1 (Blender as a Python module: cp311 only), dask and ray.
#                   Network-bound: .ci/run starts it while the Rust tests build.
#   ci.sh --setup   the wheel, built once (`pip wheel ./crates/obscura-py`), installed into that
#                   venv, and the Blender extension zip bundling the same wheel; runs --deps
#                   first when the venv is missing.
#   ci.sh           both, then the pytest suites of the package and the add-on (the zip's
#                   install into Blender included).
# OBSCURA_CLI names the `obscura` binary the bit-identity tests run; unset, target/release/obscura
# is built. .ci/run passes the one its `cargo test` built (target/debug/obscura): a bake gives
# the same bits in every profile (no fast-math, a fixed summation order), which the
# bit-identity tests then check against the release wheel. pytest exits non-zero when any test
# fails or when it collects none (exit 5), and so does this script.
set -euo pipefail
cd "$(dirname "$0")/../.."
py="${OBSCURA_PYTHON:-python3.11}"
if ! command -v "$py" >/dev/null; then
  echo "ci.sh: $py not found: bpy 5.0.1 needs CPython 3.11 (set OBSCURA_PYTHON)" >&2
  exit 1
fi
venv="target/py-ci/venv"
step="${1:-all}"
start=$SECONDS

deps() {
  rm -rf "$venv"
  "$py" -m venv "$venv"
  # --no-compile: no .pyc for the thousands of modules of bpy, ray and dask that the tests never
  # import (Python compiles what they do import on first use).
  "$venv/bin/pip" install --quiet --no-compile numpy pytest trimesh bpy==5.0.1 "dask[distributed]" ray
  echo "ci.sh: venv and test dependencies $((SECONDS - start)) s"
}

setup() {
  [[ -x "$venv/bin/python" ]] || deps
  if [[ -z "${OBSCURA_CLI:-}" ]]; then
    nice -n 10 cargo build --release -p obscura-cli
  fi
  # One wheel: the extension zip bundles it and the venv installs it.
  PYTHON="$PWD/$venv/bin/python" integrations/blender/build.sh target/py-ci/blender
  "$venv/bin/pip" install --quiet --no-deps --force-reinstall \
    target/py-ci/blender/stage/obscura_ao/wheels/obscura-*.whl
  "$venv/bin/python" -c "import obscura; print('obscura', obscura.__version__, obscura.DEFAULTS)"
  echo "ci.sh: wheel, install and zip $((SECONDS - start)) s"
}

case "$step" in
  --deps) deps; exit 0 ;;
  --setup) setup; exit 0 ;;
  all) setup ;;
  *) echo "ci.sh: unknown step $step (--deps, --setup or nothing)" >&2; exit 2 ;;
esac
built=$SECONDS
cli="${OBSCURA_CLI:-$PWD/target/release/obscura}"
# Outside the repository root, so that `import obscura` is the installed package.
(cd target/py-ci && OBSCURA_CLI="$cli" \
  OBSCURA_BLENDER_ZIP="$PWD/blender/obscura_ao.zip" \
  "$PWD/venv/bin/python" -m pytest -q -p no:cacheprovider \
  ../../crates/obscura-py/tests ../../integrations/blender/tests)
echo "ci.sh: tests $((SECONDS - built)) s"
