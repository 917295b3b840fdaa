// Writes the reference decoding of a compressed glTF: read with glTF Transform, whose Draco
// decoder is Google's (draco3dgltf) and whose meshopt decoder is meshoptimizer's own
// (meshoptimizer.js), then written with the compression extensions removed, so that accessors
// keep their order and vertices the decoder's order. KHR_mesh_quantization is kept.
// The Rust test tests/gltf_compressed.rs compares obscura's decoding against these files.
//
// usage: node .ci/gltf-decode.mjs IN.glb OUT.glb
import { createRequire } from 'node:module';

const require = createRequire(process.env.GLTF_TOOLS_MODULES + '/');
const { NodeIO } = require('@gltf-transform/core');
const { ALL_EXTENSIONS } = require('@gltf-transform/extensions');
const draco3d = require('draco3dgltf');
const { MeshoptDecoder } = require('meshoptimizer');

const [input, output] = process.argv.slice(2);
await MeshoptDecoder.ready;
const io = new NodeIO()
    .registerExtensions(ALL_EXTENSIONS)
    .registerDependencies({
        'draco3d.decoder': await draco3d.createDecoderModule(),
        'meshopt.decoder': MeshoptDecoder,
    });
const doc = await io.read(input);
for (const ext of doc.getRoot().listExtensionsUsed()) {
    if (/draco|meshopt/i.test(ext.extensionName)) ext.dispose();
}
await io.write(output, doc);
