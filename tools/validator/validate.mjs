// Print the Khronos glTF-Validator report of each file given on the command line as JSON.
// Usage: node validate.mjs FILE.glb [FILE.gltf ...]
// Output: one JSON document, an array with one report per file (in argument order).
// Exit code: 0 when every file validated (whatever its issues), 2 on bad usage or unreadable input.
import { readFile } from "node:fs/promises";
import path from "node:path";
import validator from "gltf-validator";

const files = process.argv.slice(2);
if (files.length === 0) {
  console.error("usage: node validate.mjs FILE.glb [FILE.gltf ...]");
  process.exit(2);
}

async function validateOne(file) {
  const data = await readFile(file);
  return validator.validateBytes(new Uint8Array(data), {
    uri: path.basename(file),
    maxIssues: 1000,
    // Exports are self-contained; an external reference is a bug worth reporting.
    externalResourceFunction: (uri) => Promise.reject(new Error(`external resource ${uri} not allowed`)),
  });
}

try {
  const reports = [];
  for (const f of files) reports.push(await validateOne(f));
  process.stdout.write(JSON.stringify(reports) + "\n");
} catch (err) {
  console.error(`validate.mjs: ${err}`);
  process.exit(2);
}
