#!/usr/bin/env bash
# Installs the npm tools the glTF checks use, pinned, into target/gltf-tools (never into the
# repository): the Khronos glTF validator, glTF Transform's CLI and gltfpack. Idempotent: a
# second run with the same versions installs nothing. Prints the folder of the binaries.
set -euo pipefail
cd "$(dirname "$0")/.."
TOOLS=target/gltf-tools
VALIDATOR=gltf-validator@2.0.0-dev.3.10
TRANSFORM=@gltf-transform/cli@4.5.1
GLTFPACK=gltfpack@1.3.0
if ! command -v npm >/dev/null 2>&1 || ! command -v node >/dev/null 2>&1; then
    echo "gltf-tools: node and npm are needed (Debian: apt-get install nodejs npm)" >&2
    exit 1
fi
stamp="$TOOLS/.installed"
mkdir -p target
# One npm install at a time into the folder (a second caller waits, then finds the stamp).
if command -v flock >/dev/null 2>&1; then
    exec 8>target/gltf-tools.lock
    flock 8
fi
want="$VALIDATOR $TRANSFORM $GLTFPACK"
if [[ ! -f "$stamp" || "$(cat "$stamp")" != "$want" ]]; then
    mkdir -p "$TOOLS"
    npm install --prefix "$TOOLS" --no-audit --no-fund --loglevel=error \
        "$VALIDATOR" "$TRANSFORM" "$GLTFPACK" >&2
    echo "$want" > "$stamp"
fi
echo "$PWD/$TOOLS/node_modules/.bin"
