// render_tile.mjs: load and render one baked tile in a real glTF client.
//
//   node render_tile.mjs TILE.glb OUT.png [--min-coverage 0.2]
//
// gltf-validator (validate_gltf.mjs) does not decode Draco, so this is the
// check that the compressed mesh and its embedded texture actually decode and
// draw: three.js GLTFLoader + DRACOLoader (the wasm decoder shipped in
// node_modules/three) in headless Debian chromium driven by playwright-core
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
import http from 'node:http';
import os from 'node:os';
import path from 'node:path';
import { fileURLToPath } from 'node:url';
import { chromium } from 'playwright-core';

const HERE = path.dirname(fileURLToPath(import.meta.url));
const CHROMIUM = process.env.CHROMIUM || '/usr/bin/chromium';
const WATCHDOG_MS = Number(process.env.RENDER_TILE_TIMEOUT_MS) || 55_000;
const MIME = { '.html': 'text/html', '.js': 'text/javascript', '.mjs': 'text/javascript', '.wasm': 'application/wasm',
               '.glb': 'model/gltf-binary', '.json': 'application/json', '.png': 'image/png' };

function usage(msg) {
  if (msg) console.error(msg);
  console.error('usage: node render_tile.mjs TILE.glb OUT.png [--min-coverage FRACTION]');
  process.exit(2);
}

// Static server: / -> this directory's render_page.html, /node_modules/ -> our
// node_modules, /tile/ -> the tile's directory. Nothing else.
function startServer(tileDir) {
  const roots = { '/node_modules/': path.join(HERE, 'node_modules'), '/tile/': tileDir };
  const server = http.createServer((req, res) => {
    let file = null;
    let pathname = '';
    try {
      pathname = decodeURIComponent(new URL(req.url, 'http://127.0.0.1').pathname);
    } catch {
      // malformed URL: 404
    }
    if (pathname === '/render_page.html') file = path.join(HERE, 'render_page.html');
    for (const [prefix, root] of Object.entries(roots)) {
      if (pathname.startsWith(prefix)) {
        const f = path.resolve(root, '.' + pathname.slice(prefix.length - 1));
        if (f.startsWith(root + path.sep)) file = f;
      }
    }
    fs.readFile(file ?? '', (err, data) => {
      if (err) {
        res.writeHead(404).end('not found');
        return;
      }
      res.writeHead(200, { 'Content-Type': MIME[path.extname(file)] || 'application/octet-stream' }).end(data);
    });
  });
  return new Promise((resolve, reject) => {
    server.once('error', reject);
    server.listen(0, '127.0.0.1', () => resolve(server));
  });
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

  const profile = fs.mkdtempSync(path.join(os.tmpdir(), 'clearroute-render-'));
  let server = null;
  let context = null;
  let cleaned = false;
  const cleanupSync = () => {
    if (cleaned) return;
    cleaned = true;
    server?.closeAllConnections();
    server?.close();
    fs.rmSync(profile, { recursive: true, force: true, maxRetries: 3 });
  };
  // On timeout or signal: exit right away. playwright-core's own 'exit'
  // handler SIGKILLs the browser it launched; ours (moved behind it once the
  // browser is up, so it runs after that one) removes the server and profile.
  const bail = (code, why) => {
    console.error(`render_tile: ${why}`);
    process.exit(code);
  };
  const watchdog = setTimeout(() => bail(124, `timed out after ${WATCHDOG_MS / 1000} s`), WATCHDOG_MS);
  for (const sig of ['SIGINT', 'SIGTERM', 'SIGHUP']) process.on(sig, () => bail(130, `got ${sig}`));

  const problems = [];
  try {
    process.on('exit', cleanupSync);
    server = await startServer(path.dirname(tile));
    const port = server.address().port;
    context = await chromium.launchPersistentContext(profile, {
      executablePath: CHROMIUM,
      headless: true,
      args: ['--no-sandbox', '--disable-gpu', '--disable-background-networking', '--disable-component-update',
             '--disable-sync', '--no-first-run', '--disable-quic'],
      viewport: { width: 1024, height: 768 },
      handleSIGINT: false, handleSIGTERM: false, handleSIGHUP: false,
      timeout: 20_000,
    });
    process.off('exit', cleanupSync).on('exit', cleanupSync);
    const page = context.pages()[0] ?? (await context.newPage());
    page.on('pageerror', (e) => problems.push(`page error: ${e.message}`));
    page.on('console', (m) => { if (m.type() === 'error') problems.push(`console: ${m.text()}`); });
    page.on('requestfailed', (r) => problems.push(`request failed: ${r.url()}`));

    const url = `http://127.0.0.1:${port}/render_page.html?tile=/tile/${encodeURIComponent(path.basename(tile))}`;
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
    for (const p of problems) console.error(`  ${p}`);
    return 1;
  } finally {
    clearTimeout(watchdog);
    const closing = context?.close().catch(() => {});
    // Do not hang on a stuck browser: give it 5 s, then exit (and kill it).
    await Promise.race([closing, new Promise((r) => setTimeout(r, 5_000).unref())]);
    cleanupSync();
  }
}

main().then((code) => process.exit(code));
