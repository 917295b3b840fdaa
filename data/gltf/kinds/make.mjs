// The glTF corpus of data/gltf/kinds (README there): small scenes of the kinds of asset people
// ship (several texture sets, a shared image, skin, morph targets, instancing, a UV-less
// primitive, texCoord 1 over tiled UVs, mirrored UVs, wrap modes, texture transforms, a
// camera, Draco and meshopt), made here from boxes, planes, cylinders and rings with tiny
// PNG textures this script encodes itself. Deterministic: a rerun writes the same bytes.
//
// usage: GLTF_TOOLS_MODULES=target/gltf-tools/node_modules node data/gltf/kinds/make.mjs OUT_DIR
// (the modules of .ci/gltf-tools.sh)
import { createRequire } from 'node:module';
import path from 'node:path';
import zlib from 'node:zlib';

const require = createRequire(process.env.GLTF_TOOLS_MODULES + '/');
const { Document, Logger, NodeIO, TextureInfo } = require('@gltf-transform/core');
const { ALL_EXTENSIONS, KHRTextureTransform } = require('@gltf-transform/extensions');
const { draco, meshopt } = require('@gltf-transform/functions');
const draco3d = require('draco3dgltf');
const { MeshoptDecoder, MeshoptEncoder } = require('meshoptimizer');

const out = process.argv[2];
if (!out) throw new Error('usage: node make.mjs OUT_DIR');
await MeshoptEncoder.ready;
await MeshoptDecoder.ready;
const io = new NodeIO()
    .setLogger(new Logger(Logger.Verbosity.WARN))
    .registerExtensions(ALL_EXTENSIONS)
    .registerDependencies({
        'draco3d.encoder': await draco3d.createEncoderModule(),
        'draco3d.decoder': await draco3d.createDecoderModule(),
        'meshopt.encoder': MeshoptEncoder,
        'meshopt.decoder': MeshoptDecoder,
    });

// ---- PNG: 8-bit RGB, filter 0 on every row, zlib from node, CRC-32 computed here.
const CRC = new Uint32Array(256).map((_, n) => {
    let c = n;
    for (let k = 0; k < 8; k++) c = c & 1 ? 0xedb88320 ^ (c >>> 1) : c >>> 1;
    return c >>> 0;
});
function crc32(bytes) {
    let c = 0xffffffff;
    for (const b of bytes) c = CRC[(c ^ b) & 0xff] ^ (c >>> 8);
    return (c ^ 0xffffffff) >>> 0;
}
function chunk(type, data) {
    const body = Buffer.concat([Buffer.from(type, 'ascii'), data]);
    const len = Buffer.alloc(4), crc = Buffer.alloc(4);
    len.writeUInt32BE(data.length);
    crc.writeUInt32BE(crc32(body));
    return Buffer.concat([len, body, crc]);
}
/** A size × size RGB PNG whose texel (x, y) is colour(x, y) = [r, g, b] (0–255). */
function png(size, colour) {
    const raw = Buffer.alloc(size * (1 + 3 * size));
    for (let y = 0; y < size; y++) {
        raw[y * (1 + 3 * size)] = 0;
        for (let x = 0; x < size; x++) raw.set(colour(x, y), y * (1 + 3 * size) + 1 + 3 * x);
    }
    const ihdr = Buffer.alloc(13);
    ihdr.writeUInt32BE(size, 0);
    ihdr.writeUInt32BE(size, 4);
    ihdr.set([8, 2, 0, 0, 0], 8); // 8 bits, RGB, deflate, filter 0, no interlace
    return new Uint8Array(Buffer.concat([
        Buffer.from([0x89, 0x50, 0x4e, 0x47, 0x0d, 0x0a, 0x1a, 0x0a]),
        chunk('IHDR', ihdr),
        chunk('IDAT', zlib.deflateSync(raw, { level: 9 })),
        chunk('IEND', Buffer.alloc(0)),
    ]));
}
const checker = (a, b, n = 2) => (x, y) => ((x >> n) + (y >> n)) % 2 ? a : b;
const gradient = (a, b) => (x) => a.map((c, i) => Math.round(c + (b[i] - c) * x / 15));

// ---- Geometry: lists of positions, normals, UVs (two sets) and triangle indices.
class Geo {
    constructor() { this.pos = []; this.nrm = []; this.uv = []; this.uv1 = []; this.idx = []; }
    vertex(p, n, uv, uv1 = uv) {
        this.pos.push(...p); this.nrm.push(...n); this.uv.push(...uv); this.uv1.push(...uv1);
        return this.pos.length / 3 - 1;
    }
    /** A quad from corner o along edges a and b (normal a × b), UVs over rect [u0, v0, u1, v1]. */
    quad(o, a, b, rect, rect1 = rect) {
        const n = norm(cross(a, b));
        const at = (s, t) => o.map((c, i) => c + s * a[i] + t * b[i]);
        const uvAt = (r, s, t) => [r[0] + s * (r[2] - r[0]), r[3] - t * (r[3] - r[1])];
        const v = [[0, 0], [1, 0], [1, 1], [0, 1]].map(([s, t]) =>
            this.vertex(at(s, t), n, uvAt(rect, s, t), uvAt(rect1, s, t)));
        this.idx.push(v[0], v[1], v[2], v[0], v[2], v[3]);
    }
    /** An axis-aligned box of centre c (lifted by LIFT) and size s; its six faces in a 3 × 2 grid of rect
     * (rect1 for TEXCOORD_1), each cell inset by a gutter. */
    box(c, s, rect = [0, 0, 1, 1], rect1 = rect) {
        const [x, y, z] = c.map((v, i) => v - s[i] / 2 + (i === 1 ? LIFT : 0)), [w, h, d] = s;
        const cell = (k, r) => {
            const [u0, v0, u1, v1] = r, cu = (u1 - u0) / 3, cv = (v1 - v0) / 2;
            const i = k % 3, j = Math.floor(k / 3);
            return inset([u0 + i * cu, v0 + j * cv, u0 + (i + 1) * cu, v0 + (j + 1) * cv]);
        };
        const faces = [
            [[x, y, z + d], [w, 0, 0], [0, h, 0]], // +z
            [[x + w, y, z], [-w, 0, 0], [0, h, 0]], // -z
            [[x + w, y, z + d], [0, 0, -d], [0, h, 0]], // +x
            [[x, y, z], [0, 0, d], [0, h, 0]], // -x
            [[x, y + h, z + d], [w, 0, 0], [0, 0, -d]], // +y
            [[x, y, z], [w, 0, 0], [0, 0, d]], // -y
        ];
        faces.forEach(([o, a, b], k) => this.quad(o, a, b, cell(k, rect), cell(k, rect1)));
        return this;
    }
    /** A ground plane of half-size r at height y, split n × n; its UVs one island, linear in
     * x and z, over rect (rect1 for TEXCOORD_1) inset by a gutter. */
    ground(r, n, rect = [0, 0, 1, 1], rect1 = rect, y = 0) {
        const step = 2 * r / n;
        const sub = (q, i, j) => {
            const [u0, v0, u1, v1] = inset(q);
            const at = (a, b) => [u0 + (u1 - u0) * a / n, v0 + (v1 - v0) * b / n];
            return [...at(i, j), ...at(i + 1, j + 1)];
        };
        for (let i = 0; i < n; i++) for (let j = 0; j < n; j++) {
            this.quad([-r + i * step, y, -r + (j + 1) * step], [step, 0, 0], [0, 0, -step],
                sub(rect, i, j), sub(rect1, i, j));
        }
        return this;
    }
    /** A tube of revolution around the y axis: radius(t) and height(t) for t in [0, 1]
     * (rows + 1 rings), segs around; u around the turn over [u0, u1], v along t over [v0, v1]
     * (inset by a gutter); the normal points outwards (or inwards with inner). */
    revolve(radius, height, rows, segs, { v0: a = 0, v1: b = 1, u0: c = 0, u1: d = 1, inner = false, cx = 0, cz = 0 } = {}) {
        const base = this.pos.length / 3, e = 1e-4, [u0, v0, u1, v1] = inset([c, a, d, b]);
        for (let r = 0; r <= rows; r++) for (let k = 0; k <= segs; k++) {
            const t = r / rows, f = 2 * Math.PI * k / segs;
            const rad = radius(t), y = height(t);
            const dr = (radius(Math.min(1, t + e)) - radius(Math.max(0, t - e)));
            const dy = (height(Math.min(1, t + e)) - height(Math.max(0, t - e)));
            // Profile tangent (dr, dy): normal in the profile plane is (dy, -dr).
            let [nr, ny] = norm([dy, -dr, 0]);
            if (inner) [nr, ny] = [-nr, -ny];
            const uv = [u0 + (u1 - u0) * k / segs, v0 + (v1 - v0) * t];
            this.vertex([cx + rad * Math.cos(f), y, cz - rad * Math.sin(f)],
                [nr * Math.cos(f), ny, -nr * Math.sin(f)], uv);
        }
        const at = (r, k) => base + r * (segs + 1) + k;
        for (let r = 0; r < rows; r++) for (let k = 0; k < segs; k++) {
            const q = [at(r, k), at(r, k + 1), at(r + 1, k + 1), at(r + 1, k)];
            if (inner) this.idx.push(q[0], q[2], q[1], q[0], q[3], q[2]);
            else this.idx.push(q[0], q[1], q[2], q[0], q[2], q[3]);
        }
        return this;
    }
}
/** A UV rect shrunk by a gutter of GUTTER on each side (so that bilinear reads at an island's
 * edge stay on that island or its dilated border). */
const GUTTER = 0.02;
const inset = ([u0, v0, u1, v1]) => [u0 + GUTTER, v0 + GUTTER, u1 - GUTTER, v1 - GUTTER];
/** The gap between the objects and the ground they stand on. */
const LIFT = 0.02;
const cross = (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
const norm = (v) => { const l = Math.hypot(...v) || 1; return v.map((c) => c / l); };
/** A closed cylinder of radius r from y0 to y1 (side, and the two caps as flat rings). */
function cylinder(g, r, y0, y1, opts = {}) {
    const { v0 = 0, v1 = 1 } = opts, v = (t) => v0 + (v1 - v0) * t;
    g.revolve(() => r, (t) => y0 + LIFT + (y1 - y0) * t, 2, 16, { ...opts, v0, v1: v(0.8) });
    g.revolve((t) => r * (1 - t), () => y1 + LIFT, 1, 16, { ...opts, v0: v(0.8), v1: v(0.9) });
    g.revolve((t) => r * t, () => y0 + LIFT, 1, 16, { ...opts, v0: v(0.9), v1 });
    return g;
}

// ---- glTF helpers.
function newDoc() {
    const doc = new Document();
    doc.createBuffer();
    return doc;
}
function accessor(doc, type, array) {
    return doc.createAccessor().setType(type).setArray(array).setBuffer(doc.getRoot().listBuffers()[0]);
}
/** A primitive of g with a material; uv: 0 = none, 1 = TEXCOORD_0, 2 = TEXCOORD_0 and _1. */
function primitive(doc, g, material, uv = 1) {
    const p = doc.createPrimitive()
        .setAttribute('POSITION', accessor(doc, 'VEC3', new Float32Array(g.pos)))
        .setAttribute('NORMAL', accessor(doc, 'VEC3', new Float32Array(g.nrm)))
        .setIndices(accessor(doc, 'SCALAR', new Uint16Array(g.idx)));
    if (uv >= 1) p.setAttribute('TEXCOORD_0', accessor(doc, 'VEC2', new Float32Array(g.uv)));
    if (uv >= 2) p.setAttribute('TEXCOORD_1', accessor(doc, 'VEC2', new Float32Array(g.uv1)));
    if (material) p.setMaterial(material);
    return p;
}
function texture(doc, name, bytes) {
    return doc.createTexture(name).setImage(bytes).setMimeType('image/png').setURI(name + '.png');
}
function material(doc, name, { colour = [1, 1, 1, 1], base = null, wrap = null } = {}) {
    const m = doc.createMaterial(name).setBaseColorFactor(colour).setRoughnessFactor(0.8).setMetallicFactor(0);
    if (base) {
        m.setBaseColorTexture(base);
        if (wrap) m.getBaseColorTextureInfo().setWrapS(wrap[0]).setWrapT(wrap[1]);
    }
    return m;
}
function meshNode(doc, scene, name, prims, translation = [0, 0, 0]) {
    const mesh = doc.createMesh(name);
    for (const p of prims) mesh.addPrimitive(p);
    const node = doc.createNode(name).setMesh(mesh).setTranslation(translation);
    scene.addChild(node);
    return node;
}
/** A camera at eye looking at the origin (rotation about y, then a tilt about x). */
function camera(doc, scene, eye) {
    const cam = doc.createCamera('camera').setType('perspective').setYFov(0.8).setZNear(0.1)
        .setZFar(100).setAspectRatio(1.5);
    const yaw = Math.atan2(eye[0], eye[2]), pitch = -Math.atan2(eye[1], Math.hypot(eye[0], eye[2]));
    const qy = [0, Math.sin(yaw / 2), 0, Math.cos(yaw / 2)], qx = [Math.sin(pitch / 2), 0, 0, Math.cos(pitch / 2)];
    const q = [ // qy · qx
        qy[3] * qx[0] + qy[0] * qx[3] + qy[1] * qx[2] - qy[2] * qx[1],
        qy[3] * qx[1] - qy[0] * qx[2] + qy[1] * qx[3] + qy[2] * qx[0],
        qy[3] * qx[2] + qy[0] * qx[1] - qy[1] * qx[0] + qy[2] * qx[3],
        qy[3] * qx[3] - qy[0] * qx[0] - qy[1] * qx[1] - qy[2] * qx[2],
    ];
    scene.addChild(doc.createNode('camera').setCamera(cam).setTranslation(eye).setRotation(q));
}
const { CLAMP_TO_EDGE, MIRRORED_REPEAT, REPEAT } = TextureInfo.WrapMode;
const RED = [200, 60, 50], CREAM = [235, 225, 200], BLUE = [60, 90, 200], GREEN = [70, 160, 80];
const GREY = [128, 128, 128], DARK = [40, 40, 40];
const written = [];
async function write(name, doc) {
    await io.write(path.join(out, name), doc);
    written.push(name);
}

// (a) own-images: a ground plane and two boxes, three materials each with its own image over
// the whole 0–1 square; (k) a camera.
{
    const doc = newDoc(), scene = doc.createScene('own-images');
    const mats = [
        material(doc, 'ground', { base: texture(doc, 'ground', png(8, checker(CREAM, GREY, 1))) }),
        material(doc, 'red box', { base: texture(doc, 'red', png(8, checker(RED, CREAM))) }),
        material(doc, 'blue box', { base: texture(doc, 'blue', png(8, gradient(BLUE, CREAM))) }),
    ];
    meshNode(doc, scene, 'ground', [primitive(doc, new Geo().ground(2, 2), mats[0])]);
    meshNode(doc, scene, 'red box', [primitive(doc, new Geo().box([0, 0.5, 0], [1, 1, 1]), mats[1])], [-0.6, 0, 0]);
    meshNode(doc, scene, 'blue box', [primitive(doc, new Geo().box([0, 0.35, 0], [0.6, 0.7, 0.6]), mats[2])], [0.5, 0, 0.2]);
    camera(doc, scene, [3, 2.5, 4]);
    await write('own-images.glb', doc);
}

// (b) shared-image: two materials (other colour factors) sharing one image, their UVs in the
// left and the right half of it.
{
    const doc = newDoc(), scene = doc.createScene('shared-image');
    const image = texture(doc, 'shared', png(16, checker(CREAM, GREY)));
    const warm = material(doc, 'warm', { base: image, colour: [1, 0.6, 0.5, 1] });
    const cool = material(doc, 'cool', { base: image, colour: [0.5, 0.7, 1, 1] });
    const left = new Geo().ground(1.5, 2, [0, 0, 0.5, 1]);
    const right = new Geo().box([0, 0.5, 0], [0.8, 1, 0.8], [0.5, 0, 1, 0.5])
        .box([0.7, 0.25, 0.5], [0.5, 0.5, 0.5], [0.5, 0.5, 1, 1]);
    meshNode(doc, scene, 'scene', [primitive(doc, left, warm), primitive(doc, right, cool)]);
    await write('shared-image.glb', doc);
}

// (c) skinned: a tube of two joints standing on a plane, its weights blending over the
// middle; an animation bends the upper joint.
async function skinned() {
    const doc = newDoc(), scene = doc.createScene('skinned');
    const image = texture(doc, 'skin', png(8, gradient(GREEN, CREAM)));
    const mat = material(doc, 'tube', { base: image });
    const tube = new Geo().revolve(() => 0.25, (t) => LIFT + 2 * t, 8, 12, { v0: 0.5, v1: 1 });
    const n = tube.pos.length / 3, joints = new Uint8Array(4 * n), weights = new Float32Array(4 * n);
    for (let i = 0; i < n; i++) {
        const y = tube.pos[3 * i + 1], w = Math.min(1, Math.max(0, (y - 0.75) / 0.5));
        joints.set([0, w > 0 ? 1 : 0, 0, 0], 4 * i);
        weights.set([1 - w, w, 0, 0], 4 * i);
    }
    const p = primitive(doc, tube, mat)
        .setAttribute('JOINTS_0', accessor(doc, 'VEC4', joints))
        .setAttribute('WEIGHTS_0', accessor(doc, 'VEC4', weights));
    const root = doc.createNode('root'), upper = doc.createNode('upper').setTranslation([0, 1, 0]);
    root.addChild(upper);
    const ibm = new Float32Array([1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1,
        1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, -1, 0, 1]);
    const skin = doc.createSkin('tube').addJoint(root).addJoint(upper).setSkeleton(root)
        .setInverseBindMatrices(accessor(doc, 'MAT4', ibm));
    const body = doc.createNode('tube').setMesh(doc.createMesh('tube').addPrimitive(p)).setSkin(skin);
    scene.addChild(root).addChild(body);
    meshNode(doc, scene, 'ground', [primitive(doc, new Geo().ground(1.5, 2, [0, 0, 1, 0.5]), mat)]);
    const s = Math.sin(Math.PI / 6);
    const sampler = doc.createAnimationSampler().setInterpolation('LINEAR')
        .setInput(accessor(doc, 'SCALAR', new Float32Array([0, 1, 2])))
        .setOutput(accessor(doc, 'VEC4', new Float32Array([0, 0, 0, 1, 0, 0, s, Math.cos(Math.PI / 6), 0, 0, 0, 1])));
    doc.createAnimation('bend').addSampler(sampler).addChannel(
        doc.createAnimationChannel().setTargetNode(upper).setTargetPath('rotation').setSampler(sampler));
    return doc;
}
await write('skinned.glb', await skinned());

// (d) morph: a box on a plane whose top rises under one morph target; an animation drives its
// weight.
async function morph() {
    const doc = newDoc(), scene = doc.createScene('morph');
    const mat = material(doc, 'clay', { base: texture(doc, 'clay', png(8, checker(RED, CREAM, 1))) });
    const box = new Geo().box([0, 0.4, 0], [0.8, 0.8, 0.8], [0, 0, 1, 0.5]);
    const top = box.pos.length / 3;
    box.ground(1.5, 2, [0, 0.5, 1, 1]);
    const delta = new Float32Array(box.pos.length);
    for (let i = 0; i < top; i++) if (box.pos[3 * i + 1] > 0.5) delta[3 * i + 1] = 0.6;
    const p = primitive(doc, box, mat)
        .addTarget(doc.createPrimitiveTarget('rise').setAttribute('POSITION', accessor(doc, 'VEC3', delta)));
    const mesh = doc.createMesh('box').addPrimitive(p).setWeights([0]);
    const node = doc.createNode('box').setMesh(mesh);
    scene.addChild(node);
    const sampler = doc.createAnimationSampler().setInterpolation('LINEAR')
        .setInput(accessor(doc, 'SCALAR', new Float32Array([0, 1, 2])))
        .setOutput(accessor(doc, 'SCALAR', new Float32Array([0, 1, 0])));
    doc.createAnimation('rise').addSampler(sampler).addChannel(
        doc.createAnimationChannel().setTargetNode(node).setTargetPath('weights').setSampler(sampler));
    return doc;
}
await write('morph.glb', await morph());

// (e) instanced: one textured box mesh (its UVs in the lower-left quarter) used by four nodes
// on a plane; (k) a camera.
{
    const doc = newDoc(), scene = doc.createScene('instanced');
    const crate = material(doc, 'crate', { base: texture(doc, 'crate', png(8, checker(BLUE, CREAM))) });
    const floor = material(doc, 'floor', { base: texture(doc, 'floor', png(8, gradient(GREY, CREAM))) });
    meshNode(doc, scene, 'floor', [primitive(doc, new Geo().ground(2, 2), floor)]);
    const box = new Geo().box([0, 0.3, 0], [0.6, 0.6, 0.6], [0, 0, 0.5, 0.5]);
    const mesh = doc.createMesh('crate').addPrimitive(primitive(doc, box, crate));
    for (const [k, t] of [[-0.7, -0.7], [0.1, -0.6], [-0.5, 0.2], [0.7, 0.5]].entries()) {
        scene.addChild(doc.createNode('crate ' + k).setMesh(mesh).setTranslation([t[0], 0, t[1]]));
    }
    camera(doc, scene, [-3, 3, 3]);
    await write('instanced.glb', doc);
}

// (f) glass: a UV-less glass cylinder (its own primitive) beside a textured base and wall.
{
    const doc = newDoc(), scene = doc.createScene('glass');
    const wood = material(doc, 'wood', { base: texture(doc, 'wood', png(8, gradient([150, 100, 60], [220, 180, 120]))) });
    const glass = material(doc, 'glass', { colour: [0.8, 0.9, 1, 0.3] }).setAlphaMode('BLEND');
    const base = new Geo().ground(1.2, 2, [0, 0, 1, 0.5]).box([0, 0.5, -0.8], [2, 1, 0.2], [0, 0.5, 1, 1]);
    const cup = cylinder(new Geo(), 0.3, 0, 0.8);
    meshNode(doc, scene, 'table', [primitive(doc, base, wood), primitive(doc, cup, glass, 0)]);
    await write('glass.glb', doc);
}

// (g) texcoord1: TEXCOORD_0 tiled twice (0–2) under REPEAT for the base colour, TEXCOORD_1
// unique over 0–1 for the occlusionTexture the input already has (texCoord 1).
{
    const doc = newDoc(), scene = doc.createScene('texcoord1');
    const tiles = texture(doc, 'tiles', png(8, checker(CREAM, RED, 1)));
    const oldAo = texture(doc, 'old-ao', png(8, () => [255, 255, 255]));
    const m = material(doc, 'tiled', { base: tiles, wrap: [REPEAT, REPEAT] }).setOcclusionTexture(oldAo);
    m.getOcclusionTextureInfo().setTexCoord(1);
    // Ground: UV0 over 0–2 (tiled twice), UV1 the left half; a box: UV0 over 0–2, UV1 the
    // right half.
    const g = new Geo().ground(1.5, 2, [0, 0, 2, 2], [0, 0, 0.5, 1])
        .box([0, 0.4, 0], [0.8, 0.8, 0.8], [0, 0, 2, 2], [0.5, 0, 1, 1]);
    meshNode(doc, scene, 'tiled', [primitive(doc, g, m, 2)]);
    await write('texcoord1.glb', doc);
}

// (h) mirrored: a plane with a box on its left only; the left and the right halves share one
// UV island (u = |x|), as a symmetric character's halves do.
{
    const doc = newDoc(), scene = doc.createScene('mirrored');
    const m = material(doc, 'mirrored', { base: texture(doc, 'half', png(8, gradient(CREAM, BLUE))) });
    const g = new Geo();
    const n = 4, r = 1, s = 2 * r / n, [u0, v0, u1, v1] = inset([0, 0, 0.5, 1]);
    for (let i = 0; i < n; i++) for (let j = 0; j < n; j++) {
        const x0 = -r + i * s, x1 = x0 + s;
        // u from |x|: the halves mirror each other (the left half's quads flip u).
        const u = (x) => u0 + (u1 - u0) * Math.abs(x) / r, v = (k) => v0 + (v1 - v0) * k / n;
        g.quad([x0, 0, -r + (j + 1) * s], [s, 0, 0], [0, 0, -s], [u(x0), v(j), u(x1), v(j + 1)]);
    }
    g.box([-0.5, 0.4, 0], [0.6, 0.8, 1.6], [0.5, 0, 1, 1]);
    meshNode(doc, scene, 'mirrored', [primitive(doc, g, m)]);
    await write('mirrored.glb', doc);
}

// (i) wrap-modes: two materials whose textures use other wrap modes (CLAMP_TO_EDGE and
// MIRRORED_REPEAT), each over its own half of 0–1.
{
    const doc = newDoc(), scene = doc.createScene('wrap-modes');
    const a = material(doc, 'clamped', { base: texture(doc, 'clamped', png(8, checker(GREEN, CREAM))), wrap: [CLAMP_TO_EDGE, CLAMP_TO_EDGE] });
    const b = material(doc, 'mirrored repeat', { base: texture(doc, 'mirror', png(8, checker(BLUE, CREAM))), wrap: [MIRRORED_REPEAT, MIRRORED_REPEAT] });
    meshNode(doc, scene, 'scene', [
        primitive(doc, new Geo().ground(1.5, 2, [0, 0, 0.5, 1]), a),
        primitive(doc, new Geo().box([0, 0.5, 0], [0.8, 1, 0.8], [0.5, 0, 1, 1]), b),
    ]);
    await write('wrap-modes.glb', doc);
}

// (j) texture-transform: KHR_texture_transform on both materials' base-colour textures, the
// UVs in 0–1, each material in its own half: the left half scaled by ½ (to [0, ¼] × [0, ½]),
// the right half scaled by ½, turned by π and offset by (1, 1) (to [½, ¾] × [½, 1]), so that
// the two stay apart after their transforms.
{
    const doc = newDoc(), scene = doc.createScene('texture-transform');
    const ext = doc.createExtension(KHRTextureTransform);
    const a = material(doc, 'offset scale', { base: texture(doc, 'stripes', png(8, (x) => x % 4 < 2 ? RED : CREAM)) });
    a.getBaseColorTextureInfo().setExtension('KHR_texture_transform',
        ext.createTransform().setScale([0.5, 0.5]));
    const b = material(doc, 'rotated', { base: texture(doc, 'rings', png(8, (x, y) => (Math.abs(x - 3.5) + Math.abs(y - 3.5)) % 3 < 1.5 ? DARK : CREAM)) });
    b.getBaseColorTextureInfo().setExtension('KHR_texture_transform',
        ext.createTransform().setScale([0.5, 0.5]).setRotation(Math.PI).setOffset([1, 1]));
    meshNode(doc, scene, 'scene', [
        primitive(doc, new Geo().ground(1.5, 2, [0, 0, 0.5, 1]), a),
        primitive(doc, new Geo().box([0, 0.5, 0], [0.8, 1, 0.8], [0.5, 0, 1, 1]), b),
    ]);
    await write('texture-transform.glb', doc);
}

// (m) untextured: a cylinder inside a ring on a plane, UVs (cylindrical, and planar on the
// plane) but no texture in any material.
{
    const doc = newDoc(), scene = doc.createScene('untextured');
    const grey = material(doc, 'grey', { colour: [0.7, 0.7, 0.7, 1] });
    const red = material(doc, 'red', { colour: [0.8, 0.3, 0.2, 1] });
    const g = new Geo().ground(1.5, 2, [0, 0, 1, 0.5]);
    cylinder(g, 0.3, 0, 1, { u0: 0, u1: 0.5, v0: 0.5, v1: 0.75 });
    const ring = new Geo();
    // A ring (annulus wall of thickness 0.1, height 0.6) around the cylinder: outer, inner, top.
    ring.revolve(() => 0.7, (t) => LIFT + 0.6 * t, 2, 24, { u0: 0, u1: 1, v0: 0.75, v1: 0.85 });
    ring.revolve(() => 0.6, (t) => LIFT + 0.6 * t, 2, 24, { u0: 0, u1: 1, v0: 0.85, v1: 0.95, inner: true });
    ring.revolve((t) => 0.7 - 0.1 * t, () => LIFT + 0.6, 1, 24, { u0: 0, u1: 1, v0: 0.95, v1: 1 });
    meshNode(doc, scene, 'scene', [primitive(doc, g, grey), primitive(doc, ring, red)]);
    await write('untextured.glb', doc);
}

// (l) Draco and meshopt variants: skinned.glb through glTF Transform's draco() (edgebreaker)
// and morph.glb through its meshopt() (level high), as .ci/gltf-corpus.mjs calls them.
{
    const doc = await skinned();
    await doc.transform(draco({ method: 'edgebreaker' }));
    await write('skinned.draco.glb', doc);
    const m = await morph();
    await m.transform(meshopt({ encoder: MeshoptEncoder, level: 'high' }));
    await write('morph.meshopt.glb', m);
}
console.log(written.join('\n'));
