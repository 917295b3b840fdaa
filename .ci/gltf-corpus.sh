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
# with Google's draco3dgltf and meshoptimizer.js). gltfpack keeps the texture coordinates
# (-kv), so spot's UVs travel through every variant. The work is done by .ci/gltf-corpus.mjs
# (gltfpack's library and glTF Transform's functions in one process per core).
# Idempotent: a corpus made by the same script and tools is not made again.
set -euo pipefail
cd "$(dirname "$0")/.."
MESHES=data/meshes
OUT=target/gltf-corpus
mkdir -p target
# One maker at a time (.ci/run starts one early, beside the build; the tests start one when
# they first need the corpus): a second waits for the first and then finds the stamp.
if command -v flock >/dev/null 2>&1; then
    exec 9>target/gltf-corpus.lock
    flock 9
fi
if [[ ! -d "$MESHES" ]]; then
    echo "gltf-corpus: $MESHES is missing (the test data folder of the repository)" >&2
    exit 1
fi
bash .ci/gltf-tools.sh >/dev/null
export GLTF_TOOLS_MODULES="$PWD/target/gltf-tools/node_modules"
stamp="$(cat .ci/gltf-corpus.sh .ci/gltf-corpus.mjs target/gltf-tools/.installed | sha256sum | cut -c1-16)"
if [[ -f "$OUT/.stamp" && "$(cat "$OUT/.stamp")" == "$stamp" ]]; then
    exit 0
fi
rm -rf "$OUT" && mkdir -p "$OUT"
# Two node processes (one per core), the two largest meshes (nefertiti, stanford-bunny) in
# different ones; the script fails if either does.
node .ci/gltf-corpus.mjs "$MESHES" "$OUT" cow fandisk nefertiti teapot &
first=$!
node .ci/gltf-corpus.mjs "$MESHES" "$OUT" rocker-arm spot stanford-bunny suzanne
wait "$first"
echo "$stamp" > "$OUT/.stamp"
echo "gltf-corpus: $(ls "$OUT"/*.glb | wc -l) files in $OUT" >&2
