#!/usr/bin/env bash
# Builds the Blender extension zip (Blender 4.2+): the add-on, its manifest and the obscura
# wheel for this platform, bundled so that "Install from Disk" is the whole install.
# Usage: integrations/blender/build.sh [OUT_DIR]   (default target/blender; python: $PYTHON)
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/../.." && pwd)"
out="$(mkdir -p "${1:-$root/target/blender}" && cd "${1:-$root/target/blender}" && pwd)"
py="${PYTHON:-python3}"
stage="$out/stage/obscura_ao"
rm -rf "$out/stage" "$out/obscura_ao.zip"
mkdir -p "$stage/wheels"
nice -n 10 "$py" -m pip wheel --quiet --no-deps -w "$stage/wheels" "$root/crates/obscura-py"
cp "$here/obscura_ao/__init__.py" "$here/obscura_ao/blender_manifest.toml" "$stage/"
wheel="$(cd "$stage/wheels" && ls obscura-*.whl)"
case "$(uname -s)-$(uname -m)" in
  Linux-x86_64) platform=linux-x64 ;;
  Linux-aarch64) platform=linux-arm64 ;;
  Darwin-arm64) platform=macos-arm64 ;;
  Darwin-x86_64) platform=macos-x64 ;;
  *) platform=windows-x64 ;;
esac
printf 'platforms = ["%s"]\nwheels = ["./wheels/%s"]\n' "$platform" "$wheel" >> "$stage/blender_manifest.toml"
(cd "$stage" && "$py" -m zipfile -c "$out/obscura_ao.zip" __init__.py blender_manifest.toml wheels)
echo "$out/obscura_ao.zip"
