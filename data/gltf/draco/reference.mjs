// Google's decoding of the Draco primitives of each file named: for each, the point count,
// the triangles (point indices, in the decoder's order) and the POSITION and TEXCOORD_0 of
// every point, as JSON on stdout (the reference that
// crates/obscura/tests/library/gltf_draco_corpus.rs compares obscura's decoding against).
//
// usage: GLTF_TOOLS_MODULES=DIR/node_modules node reference.mjs FILE.glb... > google.json
// (DIR holding draco3dgltf, e.g. `npm install --prefix DIR draco3dgltf@1.5.9`)
import fs from 'node:fs';
import path from 'node:path';
import { createRequire } from 'node:module';
const require = createRequire(process.env.GLTF_TOOLS_MODULES + '/');
const draco3d = require('draco3dgltf');
const module = await draco3d.createDecoderModule();
const out = { decoder: 'draco3dgltf ' + require('draco3dgltf/package.json').version, files: {} };
for (const file of process.argv.slice(2)) {
  const bytes = fs.readFileSync(file);
  const jsonLength = bytes.readUInt32LE(12);
  const gltf = JSON.parse(bytes.subarray(20, 20 + jsonLength).toString());
  const binStart = 20 + jsonLength + 8;
  const bin = bytes.subarray(binStart, binStart + bytes.readUInt32LE(20 + jsonLength));
  const primitives = [];
  for (const mesh of gltf.meshes) for (const primitive of mesh.primitives) {
    const ext = primitive.extensions.KHR_draco_mesh_compression;
    const view = gltf.bufferViews[ext.bufferView];
    const data = bin.subarray(view.byteOffset || 0, (view.byteOffset || 0) + view.byteLength);
    const decoder = new module.Decoder();
    const buffer = new module.DecoderBuffer();
    buffer.Init(new Int8Array(data), data.length);
    const dmesh = new module.Mesh();
    const status = decoder.DecodeBufferToMesh(buffer, dmesh);
    if (!status.ok()) throw new Error(file + ': ' + status.error_msg());
    const points = dmesh.num_points();
    const values = (name) => {
      const attribute = decoder.GetAttributeByUniqueId(dmesh, ext.attributes[name]);
      const n = attribute.num_components();
      const array = new module.DracoFloat32Array();
      decoder.GetAttributeFloatForAllPoints(dmesh, attribute, array);
      const v = [];
      for (let i = 0; i < points * n; i++) v.push(array.GetValue(i));
      module.destroy(array);
      return v;
    };
    const face = new module.DracoUInt32Array();
    const triangles = [];
    for (let f = 0; f < dmesh.num_faces(); f++) {
      decoder.GetFaceFromMesh(dmesh, f, face);
      triangles.push([face.GetValue(0), face.GetValue(1), face.GetValue(2)]);
    }
    primitives.push({ points, triangles, POSITION: values('POSITION'), TEXCOORD_0: values('TEXCOORD_0') });
    for (const o of [face, dmesh, buffer, decoder]) module.destroy(o);
  }
  out.files[path.basename(file)] = primitives;
}
process.stdout.write(JSON.stringify(out) + '\n');
