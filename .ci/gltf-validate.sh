#!/usr/bin/env bash
# The Khronos glTF validator (npm gltf-validator 2.0.0-dev.3.10) on every glTF/GLB file the
# tests write. Every file the glTF writers produce in a test build is copied into
# $OBSCURA_GLTF_SINK (crates/obscura/src/output/gltf/sink.rs); this script validates each
# file there, and the glTF inputs of data/gltf. Any validator error fails (exit 1); warnings
# are listed.
#
#   bash .ci/gltf-validate.sh              runs `cargo test --workspace` with the sink set
#                                          (target/gltf-sink), then validates
#   bash .ci/gltf-validate.sh --no-tests   validates what an earlier test run left in
#                                          $OBSCURA_GLTF_SINK (default target/gltf-sink)
set -euo pipefail
cd "$(dirname "$0")/.."
bash .ci/gltf-tools.sh >/dev/null
export GLTF_TOOLS_MODULES="$PWD/target/gltf-tools/node_modules"
SINK="${OBSCURA_GLTF_SINK:-$PWD/target/gltf-sink}"
if [[ "${1:-}" != "--no-tests" ]]; then
    rm -rf "$SINK" && mkdir -p "$SINK"
    OBSCURA_GLTF_SINK="$SINK" cargo test --workspace
fi
node .ci/gltf-validate.mjs "$SINK"
# The glTF test inputs the repository holds, so that an error in an output is never one its
# input brought.
node .ci/gltf-validate.mjs data/gltf/kinds
node .ci/gltf-validate.mjs data/gltf/draco
