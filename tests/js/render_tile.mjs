// render_tile.mjs: load and render one baked tile in a real glTF client.
//
//   node render_tile.mjs TILE.glb OUT.png [--min-coverage 0.2]
//
// gltf-validator (validate_gltf.mjs) does not decode Draco or meshopt data, so
// this is the check that the compressed mesh and its embedded texture actually
// decode and draw: three.js GLTFLoader + DRACOLoader (the wasm decoder shipped
// in node_modules/three) or its MeshoptDecoder (EXT_meshopt_compression) in headless Debian chromium driven by playwright-core
// (software WebGL via SwiftShader). The page (render_page.html) frames an
// oblique camera on the model's bounding box, renders, and compares the
// framebuffer with an empty render of the same scene.
//
// Prints one JSON object: {vertices, triangles, attributes, hasTexture,
// textureSize, bbox, nonBackgroundFraction, gl: {version, renderer}, ...} and
// writes a screenshot to OUT.png. Exits non-zero if loading fails (including
// any page error, console error or failed request, e.g. a texture that did
// not decode), there are no vertices, or less than --min-coverage of the
// image is covered by the model. A watchdog ends everything after 55 s; the browser, the HTTP server
// and the temporary profile directory are always cleaned up.

import fs from 'node:fs';
import path from 'node:path';
import { fileURLToPath } from 'node:url';
import { openBrowser } from './browser.mjs';

const HERE = path.dirname(fileURLToPath(import.meta.url));
const WATCHDOG_MS = Number(process.env.RENDER_TILE_TIMEOUT_MS) || 55_000;

function usage(msg) {
  if (msg) console.error(msg);
  console.error('usage: node render_tile.mjs TILE.glb OUT.png [--min-coverage FRACTION]');
  process.exit(2);
}

async function main() {
  const args = process.argv.slice(2);
  let minCoverage = 0.2;
  const i = args.indexOf('--min-coverage');
  if (i >= 0) {
    minCoverage = Number(args[i + 1]);
    args.splice(i, 2);
    if (!(minCoverage >= 0 && minCoverage <= 1)) usage('--min-coverage must be in [0, 1]');
  }
  if (args.length !== 2) usage();
  const tile = path.resolve(args[0]);
  const out = path.resolve(args[1]);
  if (!fs.statSync(tile, { throwIfNoEntry: false })?.isFile()) usage(`${args[0]}: no such file`);

  let session = null;
  try {
    // / -> this directory's render_page.html, /node_modules/ -> our node_modules, /tile/ -> the tile's directory.
    session = await openBrowser({ roots: { '/node_modules/': path.join(HERE, 'node_modules'), '/tile/': path.dirname(tile) },
                                  files: { '/render_page.html': path.join(HERE, 'render_page.html'),
                                           '/three_tile.mjs': path.join(HERE, 'three_tile.mjs') },
                                  timeoutMs: WATCHDOG_MS, name: 'render_tile' });
    const { page, problems } = session;
    const url = session.url(`/render_page.html?tile=/tile/${encodeURIComponent(path.basename(tile))}`);
    await page.goto(url, { timeout: 15_000 });
    await page.waitForFunction(() => window.__result, null, { timeout: 40_000, polling: 100 });
    const result = await page.evaluate(() => window.__result);
    if (!result.error) await page.locator('canvas').screenshot({ path: out, timeout: 10_000 });

    result.tile = tile;
    result.screenshot = result.error ? null : out;
    if (problems.length) result.problems = problems;
    console.log(JSON.stringify(result, null, 2));

    const failures = [];
    if (result.error) failures.push(`loading/rendering failed: ${result.error.split('\n')[0]}`);
    else {
      if (!(result.vertices > 0)) failures.push('tile has 0 vertices');
      if (!(result.nonBackgroundFraction >= minCoverage))
        failures.push(`image nearly blank: nonBackgroundFraction ${result.nonBackgroundFraction.toFixed(3)} < ${minCoverage}`);
    }
    // e.g. a texture that did not load: GLTFLoader only logs that and goes on.
    failures.push(...problems);
    for (const f of failures) console.error(`render_tile: FAIL: ${f}`);
    if (!failures.length) console.error(`render_tile: OK (${result.vertices} vertices, ${result.triangles} triangles)`);
    return failures.length ? 1 : 0;
  } catch (e) {
    console.error(`render_tile: FAIL: ${e.message ?? e}`);
    for (const p of session?.problems ?? []) console.error(`  ${p}`);
    return 1;
  } finally {
    await session?.close();
  }
}

main().then((code) => process.exit(code));
