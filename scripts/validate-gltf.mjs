#!/usr/bin/env node
// Run the Khronos glTF validator (npm `gltf-validator`) on one .gltf or .glb file.
// Prints the validator's report as JSON on stdout; exits 0 when the report has no errors,
// 1 when it has errors, 2 on usage or I/O problems (message on stderr).
// External resources (buffers, images) are read relative to the file.
import { readFile } from 'node:fs/promises';
import path from 'node:path';

let validator;
try {
  validator = await import('gltf-validator');
} catch (e) {
  console.error('validate-gltf: the npm package gltf-validator is missing; run `npm ci` in the repository root');
  process.exit(2);
}

const file = process.argv[2];
if (!file || process.argv.length > 3) {
  console.error('usage: node scripts/validate-gltf.mjs FILE.gltf|FILE.glb');
  process.exit(2);
}

let bytes;
try {
  bytes = new Uint8Array(await readFile(file));
} catch (e) {
  console.error(`validate-gltf: ${file}: ${e.message}`);
  process.exit(2);
}

const dir = path.dirname(file);
const report = await (validator.default ?? validator).validateBytes(bytes, {
  uri: path.basename(file),
  maxIssues: 0,
  externalResourceFunction: (uri) =>
    readFile(path.resolve(dir, decodeURIComponent(uri))).then((b) => new Uint8Array(b)),
});
console.log(JSON.stringify(report, null, 2));
process.exit(report.issues.numErrors > 0 ? 1 : 0);
