// cesium_tileset.mjs: a baked tileset in CesiumJS, headless, offline.
//
//   node cesium_tileset.mjs TILESET_DIR OUT.png [--max-fraction 0.25] [--inset-m 3000] [--near LON,LAT]
//
// Serves TILESET_DIR and the npm CesiumJS build on loopback, opens cesium_tileset_page.html in
// headless Debian chromium (browser.mjs) and, at CesiumJS's default zoomTo view of the tileset
// (its default maximumScreenSpaceError, 16 px, at 1024 x 768), checks:
//   - every tile the view needs settles (tileset.tilesLoaded for ten frames in a row);
//   - the tile bytes served are at most --max-fraction of the level-0 tiles' bytes (the level-0
//     files of the tileset, on disk): the pyramid, not the full detail, is what such a view loads;
//   - no cracks: with the globe hidden and the background magenta, no background pixel's ray
//     meets the ellipsoid inside the terrain's footprint shrunk by --inset-m (the footprint is
//     grid.vertex_range of the tileset's extras, its corners taken to WGS84 with GDAL's
//     gdaltransform, so the test does not trust the bake's own georeference);
//   - with --near, the same crack check at a near view (6 km from LON,LAT, 30 degrees down,
//     looking north), where tiles of several levels meet (OUT_near.png);
//   - no page error, console error, failed request, or request that leaves loopback (no ion, no
//     imagery: CesiumJS runs fully offline).
// Prints one JSON object and writes the screenshot to OUT.png. Exits non-zero on any failure; a
// watchdog ends everything after CESIUM_TILESET_TIMEOUT_MS (default 600 s).
import { spawnSync } from 'node:child_process';
import fs from 'node:fs';
import path from 'node:path';
import { fileURLToPath } from 'node:url';
import { withBrowser } from './browser.mjs';

const HERE = path.dirname(fileURLToPath(import.meta.url));
const TIMEOUT_MS = Number(process.env.CESIUM_TILESET_TIMEOUT_MS) || 600_000;

function usage(msg) {
  if (msg) console.error(msg);
  console.error('usage: node cesium_tileset.mjs TILESET_DIR OUT.png [--max-fraction F] [--inset-m M]');
  process.exit(2);
}

function option(args, name, fallback) {
  const i = args.indexOf(name);
  if (i < 0) return fallback;
  const v = Number(args[i + 1]);
  args.splice(i, 2);
  if (!Number.isFinite(v)) usage(`${name} needs a number`);
  return v;
}

// Every tile's content uri and level, from the tileset tree.
function contents(node, out = []) {
  const uri = node.content?.uri;
  if (uri) out.push({ uri, level: node.extras?.clearroute?.level ?? 0 });
  for (const c of node.children ?? []) contents(c, out);
  return out;
}

// The grid range shrunk by insetM, densified, in WGS84 lon/lat (gdaltransform from the CRS).
function insetFootprint(tileset, insetM) {
  const meta = tileset.extras.clearroute;
  const [i0, j0, i1, j1] = meta.grid.vertex_range;
  const g = meta.grid.spacing_m;
  const x0 = i0 * g + insetM, x1 = i1 * g - insetM, y0 = j0 * g + insetM, y1 = j1 * g - insetM;
  if (!(x1 > x0 && y1 > y0)) throw new Error(`the inset ${insetM} m leaves no footprint`);
  const pts = [];
  const n = 16;
  for (let k = 0; k < n; ++k) pts.push([x0 + ((x1 - x0) * k) / n, y0]);
  for (let k = 0; k < n; ++k) pts.push([x1, y0 + ((y1 - y0) * k) / n]);
  for (let k = 0; k < n; ++k) pts.push([x1 - ((x1 - x0) * k) / n, y1]);
  for (let k = 0; k < n; ++k) pts.push([x0, y1 - ((y1 - y0) * k) / n]);
  const r = spawnSync('gdaltransform', ['-s_srs', meta.crs.name, '-t_srs', 'EPSG:4326', '-output_xy'],
                      { input: pts.map((p) => `${p[0]} ${p[1]}`).join('\n') + '\n', encoding: 'utf8' });
  if (r.status !== 0) throw new Error(`gdaltransform failed: ${r.stderr}`);
  return r.stdout.trim().split('\n').map((l) => l.trim().split(/\s+/).map(Number));
}

async function main() {
  const args = process.argv.slice(2);
  const maxFraction = option(args, '--max-fraction', 0.25);
  const insetM = option(args, '--inset-m', 3000);
  const ni = args.indexOf('--near');
  const near = ni >= 0 ? args.splice(ni, 2)[1] : null;
  if (args.length !== 2) usage();
  const dir = path.resolve(args[0]);
  const out = path.resolve(args[1]);
  const tileset = JSON.parse(fs.readFileSync(path.join(dir, 'tileset.json'), 'utf8'));
  const all = contents(tileset.root);
  const level0Bytes = all.filter((c) => c.level === 0).reduce((s, c) => s + fs.statSync(path.join(dir, c.uri)).size, 0);
  const inset = insetFootprint(tileset, insetM);

  const routes = { '/page.html': path.join(HERE, 'cesium_tileset_page.html'),
                   '/cesium/': path.join(HERE, 'node_modules', 'cesium', 'Build', 'Cesium'), '/data/': dir };
  try {
    return await withBrowser({ routes, timeoutMs: TIMEOUT_MS, name: 'cesium_tileset' }, async (page, { problems, origin, server }) => {
      await page.addInitScript((poly) => { window.__inset = poly; }, inset);
      await page.goto(`${origin}/page.html?tileset=/data/tileset.json${near ? `&near=${near}` : ''}`, { timeout: 60_000 });
      const poll = { timeout: TIMEOUT_MS - 30_000, polling: 500 };
      await page.waitForFunction(() => window.__zoomTo || window.__result, null, poll);
      const early = await page.evaluate(() => window.__result);  // an error before the first view
      let served = 0;
      const servedByLevel = {};
      for (const [p, bytes] of server.sent) {
        const m = /^\/data\/tiles\/(\d+)\//.exec(p);
        if (!m) continue;
        served += bytes;
        servedByLevel[m[1]] = (servedByLevel[m[1]] ?? 0) + bytes;
      }
      let result = early;
      if (!early) {
        await page.locator('canvas').first().screenshot({ path: out, timeout: 30_000 });
        await page.evaluate(() => window.__continue());
        await page.waitForFunction(() => window.__result, null, poll);
        result = await page.evaluate(() => window.__result);
        if (!result.error && result.near) await page.locator('canvas').first().screenshot({ path: out.replace(/\.png$/, '_near.png'), timeout: 30_000 });
      }
      Object.assign(result, { tileset: dir, screenshot: result.error ? null : out, level0Bytes, servedTileBytes: served,
                              servedFraction: served / level0Bytes, servedByLevel });
      if (problems.length) result.problems = problems;
      console.log(JSON.stringify(result, null, 2));

      const failures = [];
      if (result.error) failures.push(`loading failed: ${result.error.split('\n')[0]}`);
      else {
        if (!(result.servedFraction <= maxFraction))
          failures.push(`loaded ${served} tile bytes, ${result.servedFraction.toFixed(3)} of level 0's ${level0Bytes} (at most ${maxFraction})`);
        for (const [name, view] of Object.entries({ zoomTo: result.zoomTo, near: result.near })) {
          if (!view) continue;
          if (view.holes > 0) failures.push(`${name}: ${view.holes} background pixels inside the terrain's footprint (cracks), e.g. ${JSON.stringify(view.holeExamples)}`);
          if (!(view.insideFootprint > 0.05 * 1024 * 768)) failures.push(`${name}: the footprint covers only ${view.insideFootprint} pixels`);
        }
      }
      failures.push(...problems);
      for (const f of failures) console.error(`cesium_tileset: FAIL: ${f}`);
      if (!failures.length)
        console.error(`cesium_tileset: OK (zoomTo settled in ${(result.zoomTo.settleMs / 1000).toFixed(1)} s; ` +
                      `${(100 * result.servedFraction).toFixed(1)} % of level 0's bytes; no cracks)`);
      return failures.length ? 1 : 0;
    });
  } catch (e) {
    console.error(`cesium_tileset: FAIL: ${e.message ?? e}`);
    return 1;
  }
}

main().then((code) => process.exit(code));
