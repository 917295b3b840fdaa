// Runs the Khronos glTF validator (npm gltf-validator) on every .gltf/.glb in the given files
// and folders (recursively). Prints each file's errors and warnings; exits 1 if any file has
// an error (or none was found), 0 otherwise. Used by .ci/gltf-validate.sh.
//
// usage: node .ci/gltf-validate.mjs PATH...   (NODE_PATH must reach gltf-validator)
import { createRequire } from 'node:module';
import fs from 'node:fs';
import path from 'node:path';

const require = createRequire(process.env.GLTF_TOOLS_MODULES + '/');
const validator = require('gltf-validator');

function collect(p, out) {
    const stat = fs.statSync(p);
    if (stat.isDirectory()) {
        for (const name of fs.readdirSync(p).sort()) collect(path.join(p, name), out);
    } else if (/\.(gltf|glb)$/i.test(p)) {
        out.push(p);
    }
}

const files = [];
for (const arg of process.argv.slice(2)) collect(arg, files);
if (files.length === 0) {
    console.error('gltf-validate: no .gltf or .glb files in ' + process.argv.slice(2).join(' '));
    process.exit(1);
}
let failed = 0;
let warned = 0;
for (const file of files) {
    const report = await validator.validateBytes(new Uint8Array(fs.readFileSync(file)), {
        uri: path.basename(file),
        maxIssues: 0,
        externalResourceFunction: (uri) =>
            fs.promises.readFile(path.resolve(path.dirname(file), decodeURIComponent(uri)))
                .then((data) => new Uint8Array(data)),
    });
    const { numErrors, numWarnings, messages } = report.issues;
    if (numErrors > 0) failed++;
    if (numWarnings > 0) warned++;
    for (const m of messages.filter((m) => m.severity <= 1)) {
        const kind = m.severity === 0 ? 'error' : 'warning';
        console.log(`${file}: ${kind} ${m.code} at ${m.pointer ?? m.offset ?? ''}: ${m.message}`);
    }
}
console.log(`gltf-validate: ${files.length} files, ${failed} with errors, ${warned} with warnings ` +
    `(gltf-validator ${validator.version()})`);
process.exit(failed > 0 ? 1 : 0);
