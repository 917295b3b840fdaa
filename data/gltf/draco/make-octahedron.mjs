// An octahedron whose top apex has, around its closed fan of four faces f0..f3, texture
// coordinates A, B, A, A (f1 is a UV island of its own) and normals n, n, n, m (f3 is flat
// shaded): f0 and f2 have the same attribute values at the apex but are separated by f1 and
// f3, so Google's Draco decoder makes them two points (with equal values). Elsewhere the
// attributes are continuous (smooth normals, UVs by position). Written as octahedron.plain.glb.
import { createRequire } from 'node:module';
const require = createRequire(process.env.GLTF_TOOLS_MODULES + '/');
const { Document, NodeIO } = require('@gltf-transform/core');
const top = [0, 0, 1], bottom = [0, 0, -1];
const base = [[1, 0, 0], [0, 1, 0], [-1, 0, 0], [0, -1, 0]];
const faces = [];
for (let k = 0; k < 4; k++) faces.push([top, base[k], base[(k + 1) % 4]]);
for (let k = 0; k < 4; k++) faces.push([bottom, base[(k + 1) % 4], base[k]]);
const unit = (v) => { const l = Math.hypot(...v); return v.map((c) => c / l); };
const sub = (a, b) => a.map((c, i) => c - b[i]);
const cross = (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
const pos = [], nrm = [], uv = [], idx = [];
const seen = new Map();
faces.forEach((f, i) => {
  const flat = unit(cross(sub(f[1], f[0]), sub(f[2], f[0])));
  f.forEach((p, c) => {
    const n = i === 3 ? flat : unit(p);
    const t = i === 1 ? [0.9 + 0.05 * (c === 1), 0.9 + 0.05 * (c === 2)] : [0.5 + 0.25 * p[0], 0.5 + 0.25 * p[1] + 0.1 * p[2]];
    const key = [...p, ...n, ...t].join(',');
    if (!seen.has(key)) { seen.set(key, pos.length / 3); pos.push(...p); nrm.push(...n); uv.push(...t); }
    idx.push(seen.get(key));
  });
});
const doc = new Document(); const buf = doc.createBuffer();
const acc = (t, a) => doc.createAccessor().setType(t).setArray(a).setBuffer(buf);
const prim = doc.createPrimitive().setAttribute('POSITION', acc('VEC3', new Float32Array(pos)))
  .setAttribute('NORMAL', acc('VEC3', new Float32Array(nrm))).setAttribute('TEXCOORD_0', acc('VEC2', new Float32Array(uv)))
  .setIndices(acc('SCALAR', new Uint16Array(idx)));
doc.createScene().addChild(doc.createNode('octahedron').setMesh(doc.createMesh('octahedron').addPrimitive(prim)));
await new NodeIO().write('octahedron.plain.glb', doc);
