// Writes small synthetic meshes with non-manifold vertices (bowties: fans that touch at one
// vertex) as GLB, with POSITION, NORMAL and TEXCOORD_0.
import { createRequire } from 'node:module';
const require = createRequire(process.env.GLTF_TOOLS_MODULES + '/');
const { Document, NodeIO } = require('@gltf-transform/core');
function write(name, pos, nrm, uv, idx) {
  const doc = new Document();
  const buf = doc.createBuffer();
  const prim = doc.createPrimitive()
    .setAttribute('POSITION', doc.createAccessor().setType('VEC3').setArray(new Float32Array(pos)).setBuffer(buf))
    .setAttribute('NORMAL', doc.createAccessor().setType('VEC3').setArray(new Float32Array(nrm)).setBuffer(buf))
    .setAttribute('TEXCOORD_0', doc.createAccessor().setType('VEC2').setArray(new Float32Array(uv)).setBuffer(buf))
    .setIndices(doc.createAccessor().setType('SCALAR').setArray(new Uint32Array(idx)).setBuffer(buf));
  const mesh = doc.createMesh(name).addPrimitive(prim);
  doc.createScene().addChild(doc.createNode(name).setMesh(mesh));
  return new NodeIO().write(name + '.plain.glb', doc);
}
// Bowties: a row of n double-cones (two closed fans of 6 triangles sharing their apex), on a
// grid, each with a UV seam across one fan.
function bowties(n) {
  const pos = [], nrm = [], uv = [], idx = [];
  for (let b = 0; b < n; b++) {
    const ox = (b % 4) * 3, oy = Math.floor(b / 4) * 3;
    const apex = pos.length / 3;
    pos.push(ox, oy, 0); nrm.push(0, 0, 1); uv.push(0.5, 0.5);
    for (const side of [-1, 1]) {
      const ring = pos.length / 3;
      for (let k = 0; k < 6; k++) {
        const a = k * Math.PI / 3;
        pos.push(ox + side * (1 + 0.3 * Math.cos(a)), oy + 0.3 * Math.sin(a), 0.2 * side);
        const l = Math.hypot(0.2, 1); nrm.push(0, 0, 1);
        uv.push(0.5 + 0.25 * side + 0.1 * Math.cos(a), 0.5 + 0.1 * Math.sin(a));
      }
      for (let k = 0; k < 6; k++) {
        const t = [apex, ring + k, ring + (k + 1) % 6];
        idx.push(...(side < 0 ? t : [t[0], t[2], t[1]]));
      }
      // a cap closing the cone
      const c = pos.length / 3;
      pos.push(ox + side * 1.5, oy, 0.2 * side); nrm.push(0, 0, 1); uv.push(0.5 + 0.4 * side, 0.5);
      for (let k = 0; k < 6; k++) {
        const t = [c, ring + (k + 1) % 6, ring + k];
        idx.push(...(side < 0 ? t : [t[0], t[2], t[1]]));
      }
    }
  }
  return write('bowties', pos, nrm, uv, idx);
}
await bowties(8);
