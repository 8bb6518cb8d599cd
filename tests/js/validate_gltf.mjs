// validate_gltf.mjs: run the Khronos glTF validator on baked tiles.
//
//   node validate_gltf.mjs FILE_OR_DIR...
//
// Every .glb given (directories are searched recursively) is checked with
// gltf-validator's validateBytes. A tile must be self-contained, so any
// external resource (a .bin or image referenced by URI) is rejected and shows
// up as an error. A file passes with 0 errors and 0 warnings; infos and hints
// are counted but tolerated (Draco tiles always give two infos:
// UNSUPPORTED_EXTENSION KHR_draco_mesh_compression and UNUSED_OBJECT for the
// compressed bufferView; meshopt tiles UNSUPPORTED_EXTENSION
// EXT_meshopt_compression and UNUSED_OBJECT for the CESIUM_tile_edges accessors).
//
// What this does NOT check: the validator decodes neither Draco nor meshopt
// data, and does not know EXT_meshopt_compression's JSON, so it sees the
// accessors, bufferViews and buffers around them (counts, strides, min/max, the
// fallback buffer's size) only. Whether the compressed mesh actually decodes and
// renders is checked by render_tile.mjs; the meshopt layout rules by
// tests/bake/test_encode_meshopt.cpp.
//
// Output: one line per file `path: errors=E warnings=W infos=I hints=H`, then
// each error/warning message indented, and a final `N passed, M failed`.
// Exit 0 only if at least one file was checked and all passed.

import fs from 'node:fs';
import path from 'node:path';
import { validateBytes, version } from 'gltf-validator';

const SEVERITY = ['error', 'warning', 'info', 'hint'];

function collect(arg, out) {
  let st;
  try {
    st = fs.statSync(arg);
  } catch (e) {
    console.error(`${arg}: no such file or directory`);
    out.missing.push(arg);
    return;
  }
  if (st.isDirectory()) {
    for (const ent of fs.readdirSync(arg, { withFileTypes: true }).sort((a, b) => a.name.localeCompare(b.name))) {
      const p = path.join(arg, ent.name);
      if (ent.isDirectory()) collect(p, out);
      else if (ent.name.toLowerCase().endsWith('.glb')) out.files.push(p);
    }
  } else {
    out.files.push(arg);
  }
}

async function validateFile(file) {
  const bytes = new Uint8Array(fs.readFileSync(file));
  const report = await validateBytes(bytes, {
    uri: path.basename(file),
    format: 'glb',
    maxIssues: 0,
    writeTimestamp: false,
    externalResourceFunction: (uri) =>
      Promise.reject(new Error(`external resource '${uri}' not allowed: tiles must be self-contained GLBs`)),
  });
  return report;
}

async function main() {
  const args = process.argv.slice(2);
  if (args.length === 0) {
    console.error('usage: node validate_gltf.mjs FILE_OR_DIR...');
    return 2;
  }
  const found = { files: [], missing: [] };
  for (const a of args) collect(a, found);
  if (found.files.length === 0) {
    console.error(`no .glb files found in: ${args.join(' ')}`);
    console.log('0 passed, 0 failed');
    return 1;
  }

  let passed = 0;
  let failed = found.missing.length;
  for (const file of found.files) {
    let report;
    try {
      report = await validateFile(file);
    } catch (e) {
      // Rejection means the validator could not even parse the container.
      console.log(`${file}: validator rejected the file: ${e}`);
      failed++;
      continue;
    }
    const is = report.issues;
    console.log(`${file}: errors=${is.numErrors} warnings=${is.numWarnings} infos=${is.numInfos} hints=${is.numHints}`);
    for (const m of is.messages) {
      if (m.severity <= 1) console.log(`  ${SEVERITY[m.severity]} ${m.code} ${m.pointer ?? ''}: ${m.message}`);
    }
    if (is.numErrors === 0 && is.numWarnings === 0) passed++;
    else failed++;
  }
  console.log(`gltf-validator ${version()}`);
  console.log(`${passed} passed, ${failed} failed`);
  return failed === 0 ? 0 : 1;
}

main().then(
  (code) => process.exit(code),
  (e) => {
    console.error(e);
    process.exit(1);
  },
);
