// The compressed glTF corpus of .ci/gltf-corpus.sh for some of the shared meshes, in one node
// process: gltfpack through its library (the same Wasm its CLI runs), glTF Transform's
// `meshopt` and `draco` transforms called as its CLI calls them (the CLI's defaults, then
// `unpartition` for a .glb), and each compressed file's reference decoding (as
// below). One process instead of 64 CLI and node starts (0.9 s each for glTF Transform's
// CLI): see docs/build.md.
//
// The reference decoding: read with glTF Transform, whose Draco decoder is Google's
// (draco3dgltf) and whose meshopt decoder is meshoptimizer's own (meshoptimizer.js), then
// written with the compression extensions removed, so that accessors keep their order and
// vertices the decoder's order; KHR_mesh_quantization is kept. The Rust test
// tests/library/gltf_compressed.rs compares obscura's decoding against these files.
//
// usage: node .ci/gltf-corpus.mjs MESH_DIR OUT_DIR NAME...
import { createRequire } from 'node:module';
import fs from 'node:fs';
import path from 'node:path';

const require = createRequire(process.env.GLTF_TOOLS_MODULES + '/');
const { Logger, NodeIO } = require('@gltf-transform/core');
const { ALL_EXTENSIONS } = require('@gltf-transform/extensions');
const { draco, meshopt, unpartition } = require('@gltf-transform/functions');
const draco3d = require('draco3dgltf');
const { MeshoptDecoder, MeshoptEncoder } = require('meshoptimizer');
const gltfpack = await import(require.resolve('gltfpack/library.js'));

const [meshes, out, ...names] = process.argv.slice(2);
await MeshoptDecoder.ready;
await MeshoptEncoder.ready;
// Warnings only, as the CLI's output went to /dev/null but its warnings to stderr.
const io = new NodeIO()
    .setLogger(new Logger(Logger.Verbosity.WARN))
    .registerExtensions(ALL_EXTENSIONS)
    .registerDependencies({
        'draco3d.decoder': await draco3d.createDecoderModule(),
        'draco3d.encoder': await draco3d.createEncoderModule(),
        'meshopt.decoder': MeshoptDecoder,
        'meshopt.encoder': MeshoptEncoder,
    });
const files = {
    read: (p) => fs.readFileSync(p),
    write: (p, data) => fs.writeFileSync(p, data),
};

// gltf-transform CLI: read, transform, then unpartition for a .glb, then write.
async function transform(input, output, step) {
    const doc = await io.read(input);
    await doc.transform(step, unpartition());
    await io.write(output, doc);
}

async function decodeReference(input, output) {
    const doc = await io.read(input);
    for (const ext of doc.getRoot().listExtensionsUsed()) {
        if (/draco|meshopt/i.test(ext.extensionName)) ext.dispose();
    }
    await io.write(output, doc);
}

for (const name of names) {
    const obj = path.join(meshes, `${name}.obj`);
    const o = path.join(out, name);
    await gltfpack.pack(['-i', obj, '-o', `${o}.plain.glb`, '-kv', '-noq'], files);
    await gltfpack.pack(['-i', obj, '-o', `${o}.quantized.glb`, '-kv'], files);
    await gltfpack.pack(['-i', obj, '-o', `${o}.meshopt.glb`, '-kv', '-c'], files);
    await gltfpack.pack(['-i', obj, '-o', `${o}.meshopt-cc.glb`, '-kv', '-cc'], files);
    const plain = `${o}.plain.glb`;
    await transform(plain, `${o}.gt-meshopt.glb`, meshopt({ encoder: MeshoptEncoder, level: 'high' }));
    await transform(plain, `${o}.draco.glb`, draco({ method: 'edgebreaker' }));
    await transform(plain, `${o}.draco-seq.glb`, draco({ method: 'sequential' }));
    for (const v of ['meshopt', 'meshopt-cc', 'gt-meshopt', 'draco', 'draco-seq']) {
        await decodeReference(`${o}.${v}.glb`, `${o}.${v}.ref.glb`);
    }
}
