// Print the Khronos glTF-Validator report of each file given on the command line as JSON.
// Usage: node validate.mjs [--external] FILE.glb [FILE.gltf ...]
// --external: a .gltf may name files beside it (export --separate: .bin, PNG textures); they are
// read from the file's own folder only (a URI leaving it is an error). Without it, any external
// reference is an error: exports are self-contained.
// Output: one JSON document, an array with one report per file (in argument order).
// Exit code: 0 when every file validated (whatever its issues), 2 on bad usage or unreadable input.
import { readFile } from "node:fs/promises";
import path from "node:path";
import validator from "gltf-validator";

const args = process.argv.slice(2);
const external = args.includes("--external");
const files = args.filter((a) => a !== "--external");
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
    externalResourceFunction: (uri) => {
      if (!external) return Promise.reject(new Error(`external resource ${uri} not allowed`));
      const dir = path.resolve(path.dirname(file));
      const target = path.resolve(dir, decodeURIComponent(uri));
      if (path.dirname(target) !== dir) return Promise.reject(new Error(`${uri} is outside ${dir}`));
      return readFile(target).then((b) => new Uint8Array(b));
    },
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
