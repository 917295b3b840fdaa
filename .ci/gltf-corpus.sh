#!/usr/bin/env bash
# Test setup: generates the compressed glTF corpus that tests/gltf_compressed.rs reads, into
# target/gltf-corpus (nothing it generates is ever copied into the repository). For each
# shared mesh (data/meshes/*.obj):
#   NAME.plain.glb        gltfpack -noq: uncompressed floats
#   NAME.quantized.glb    gltfpack: KHR_mesh_quantization (integer positions)
#   NAME.meshopt.glb      gltfpack -c: EXT_meshopt_compression + quantization
#   NAME.meshopt-cc.glb   gltfpack -cc: meshopt with the higher-compression filters
#   NAME.gt-meshopt.glb   gltf-transform meshopt: glTF Transform's meshopt (with its filters)
#   NAME.draco.glb        gltf-transform draco: KHR_draco_mesh_compression, edgebreaker
#   NAME.draco-seq.glb    gltf-transform draco --method sequential
# and, for each compressed file, NAME.VARIANT.ref.glb: its reference decoding (glTF Transform
# with Google's draco3dgltf and meshoptimizer.js, .ci/gltf-decode.mjs). gltfpack keeps the
# texture coordinates (-kv), so spot's UVs travel through every variant.
# Idempotent: a corpus made by the same script and tools is not made again.
set -euo pipefail
cd "$(dirname "$0")/.."
BIN="$(bash .ci/gltf-tools.sh)"
export GLTF_TOOLS_MODULES="$PWD/target/gltf-tools/node_modules"
MESHES=data/meshes
OUT=target/gltf-corpus
if [[ ! -d "$MESHES" ]]; then
    echo "gltf-corpus: $MESHES is missing (the test data folder of the repository)" >&2
    exit 1
fi
stamp="$(cat .ci/gltf-corpus.sh .ci/gltf-decode.mjs target/gltf-tools/.installed | sha256sum | cut -c1-16)"
if [[ -f "$OUT/.stamp" && "$(cat "$OUT/.stamp")" == "$stamp" ]]; then
    exit 0
fi
rm -rf "$OUT" && mkdir -p "$OUT"
for obj in "$MESHES"/*.obj; do
    name="$(basename "$obj" .obj)"
    o="$OUT/$name"
    "$BIN/gltfpack" -i "$obj" -o "$o.plain.glb" -kv -noq >/dev/null
    "$BIN/gltfpack" -i "$obj" -o "$o.quantized.glb" -kv >/dev/null
    "$BIN/gltfpack" -i "$obj" -o "$o.meshopt.glb" -kv -c >/dev/null
    "$BIN/gltfpack" -i "$obj" -o "$o.meshopt-cc.glb" -kv -cc >/dev/null
    "$BIN/gltf-transform" meshopt "$o.plain.glb" "$o.gt-meshopt.glb" >/dev/null
    "$BIN/gltf-transform" draco "$o.plain.glb" "$o.draco.glb" >/dev/null
    "$BIN/gltf-transform" draco --method sequential "$o.plain.glb" "$o.draco-seq.glb" >/dev/null
    for v in meshopt meshopt-cc gt-meshopt draco draco-seq; do
        node .ci/gltf-decode.mjs "$o.$v.glb" "$o.$v.ref.glb"
    done
done
echo "$stamp" > "$OUT/.stamp"
echo "gltf-corpus: $(ls "$OUT"/*.glb | wc -l) files in $OUT" >&2
