// A closed "pillow" (two polar-gridded disks, rings × segments, joined at their rims) whose
// TEXCOORD_0 on each disk is polar (u = angle, v = radius): a UV seam runs along one radius
// from the rim and ends at the disk's centre, inside a closed fan. Written as `NAME.plain.glb`.
import { createRequire } from 'node:module';
const require = createRequire(process.env.GLTF_TOOLS_MODULES + '/');
const { Document, NodeIO } = require('@gltf-transform/core');
const [name, rings, segs] = [process.argv[2], +process.argv[3], +process.argv[4]];
const pos = [], nrm = [], uv = [], idx = [];
function disk(side) {
  const centre = pos.length / 3;
  pos.push(0, 0, 0.5 * side); nrm.push(0, 0, side); uv.push(0.5, 0.5);
  const ring = (r, s) => centre + 1 + (r - 1) * (segs + 1) + s;
  for (let r = 1; r <= rings; r++) for (let s = 0; s <= segs; s++) {
    const f = 2 * Math.PI * s / segs, rad = r / rings;
    pos.push(rad * Math.cos(f), rad * Math.sin(f), 0.5 * side * (1 - rad * rad)); nrm.push(0, 0, side);
    uv.push(0.5 + 0.45 * rad * Math.cos(f) * (side > 0 ? 1 : 0.5), 0.5 + 0.45 * rad * Math.sin(f));
  }
  const tri = (a, b, c) => idx.push(...(side > 0 ? [a, b, c] : [a, c, b]));
  for (let s = 0; s < segs; s++) tri(centre, ring(1, s), ring(1, s + 1));
  for (let r = 1; r < rings; r++) for (let s = 0; s < segs; s++) {
    tri(ring(r, s), ring(r + 1, s), ring(r + 1, s + 1)); tri(ring(r, s), ring(r + 1, s + 1), ring(r, s + 1));
  }
  return (s) => ring(rings, s);
}
const top = disk(1), bottom = disk(-1);
// The rims share positions (the seam between the disks is a UV seam too).
const doc = new Document(); const buf = doc.createBuffer();
const acc = (t, a) => doc.createAccessor().setType(t).setArray(a).setBuffer(buf);
const prim = doc.createPrimitive().setAttribute('POSITION', acc('VEC3', new Float32Array(pos)))
  .setAttribute('NORMAL', acc('VEC3', new Float32Array(nrm))).setAttribute('TEXCOORD_0', acc('VEC2', new Float32Array(uv)))
  .setIndices(acc('SCALAR', new Uint32Array(idx)));
doc.createScene().addChild(doc.createNode(name).setMesh(doc.createMesh(name).addPrimitive(prim)));
await new NodeIO().write(name + '.plain.glb', doc);
