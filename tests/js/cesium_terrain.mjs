// cesium_terrain.mjs: a `--layout cesium-terrain` bake as CesiumJS globe terrain, headless, offline.
//
//   node cesium_terrain.mjs TERRAIN_DIR OUT.png --reference TOOL LEVEL0_TILES_DIR --box W,S,E,N
//        [--count 200] [--seed 2026] [--max-diff-m 1]
//
// Runs TOOL (terrain_reference_heights) for the bake's own heights at COUNT seeded random points
// of the box, interpolated on the ordinary bake's decoded level-0 tiles; serves TERRAIN_DIR and the
// npm CesiumJS build on loopback; opens cesium_terrain_page.html in headless Debian chromium
// (browser.mjs), which makes Cesium3DTilesTerrainProvider.fromUrl(TERRAIN_DIR/tileset.json) the
// globe's terrain and calls sampleTerrainMostDetailed at those points. Checks:
//   - every point is sampled, from a tile of the terrain's finest level;
//   - |CesiumJS height - bake height| <= --max-diff-m at every point (prints max and mean);
//   - no page error, console error, failed request, or request that leaves loopback.
// Then a view over Andorra (elevation-ramp colours, the globe loaded) goes to OUT.png.
// Prints one JSON object; exits non-zero on any failure; a watchdog ends everything after
// CESIUM_TERRAIN_TIMEOUT_MS (default 600 s); CESIUM_TERRAIN_DEBUG=1 prints the page's console.
import { spawnSync } from 'node:child_process';
import fs from 'node:fs';
import path from 'node:path';
import { fileURLToPath } from 'node:url';
import { withBrowser } from './browser.mjs';

const HERE = path.dirname(fileURLToPath(import.meta.url));
const TIMEOUT_MS = Number(process.env.CESIUM_TERRAIN_TIMEOUT_MS) || 600_000;

function usage(msg) {
  if (msg) console.error(`cesium_terrain: ${msg}`);
  console.error('usage: node cesium_terrain.mjs TERRAIN_DIR OUT.png --reference TOOL LEVEL0_TILES_DIR --box W,S,E,N ' +
                '[--count N] [--seed S] [--max-diff-m M]');
  process.exit(2);
}

function take(args, name, n = 1) {
  const i = args.indexOf(name);
  if (i < 0) return null;
  const v = args.splice(i, n + 1).slice(1);
  if (v.length !== n) usage(`${name} needs ${n} value(s)`);
  return n === 1 ? v[0] : v;
}

async function main() {
  const args = process.argv.slice(2);
  const reference = take(args, '--reference', 2);
  const box = take(args, '--box');
  const count = Number(take(args, '--count') ?? 200);
  const seed = take(args, '--seed') ?? '2026';
  const maxDiff = Number(take(args, '--max-diff-m') ?? 1);
  if (args.length !== 2 || !reference || !box || !(count > 0) || !(maxDiff > 0)) usage();
  const dir = path.resolve(args[0]);
  const out = path.resolve(args[1]);
  const tileset = JSON.parse(fs.readFileSync(path.join(dir, 'tileset.json'), 'utf8'));
  const finest = tileset.extras.clearroute.finest_level;

  const ref = spawnSync(reference[0], [reference[1], '--box', box, '--count', String(count), '--seed', seed],
                        { encoding: 'utf8', maxBuffer: 1 << 26 });
  if (ref.status !== 0) {
    console.error(`cesium_terrain: FAIL: ${reference[0]} exited ${ref.status}: ${ref.stderr.trim()}`);
    return 1;
  }
  const points = JSON.parse(ref.stdout);
  const [w, s, e, n] = box.split(',').map(Number);

  const routes = { '/page.html': path.join(HERE, 'cesium_terrain_page.html'),
                   '/cesium/': path.join(HERE, 'node_modules', 'cesium', 'Build', 'Cesium'), '/data/': dir };
  try {
    return await withBrowser({ routes, timeoutMs: TIMEOUT_MS, name: 'cesium_terrain' }, async (page, { problems, origin }) => {
      if (process.env.CESIUM_TERRAIN_DEBUG) page.on('console', (m) => console.error(`page: ${m.text()}`));
      await page.addInitScript((p) => { window.__points = p.points; window.__view = p.view; },
                               { points, view: { lon: 0.5 * (w + e), lat: s, south: s, north: n } });
      await page.goto(`${origin}/page.html?terrain=/data/tileset.json`, { timeout: 60_000 });
      const poll = { timeout: TIMEOUT_MS - 30_000, polling: 500 };
      await page.waitForFunction(() => window.__sampled || window.__result, null, poll);
      let result = await page.evaluate(() => window.__result ?? window.__sampled);
      if (!result.error) {
        await page.evaluate(() => window.__continue());
        await page.waitForFunction(() => window.__result, null, poll);
        Object.assign(result, await page.evaluate(() => window.__result));
        if (!result.error) await page.locator('canvas').first().screenshot({ path: out, timeout: 30_000 });
      }
      const failures = [];
      let summary = { terrain: dir, points: points.length, finestLevel: finest };
      if (result.error) {
        failures.push(`CesiumJS failed: ${result.error.split('\n')[0]}`);
      } else {
        const diffs = [];
        const worst = [];
        result.heights.forEach((h, k) => {
          if (!Number.isFinite(h)) {
            failures.push(`point ${k} (${points[k][0]}, ${points[k][1]}): no height`);
            return;
          }
          const d = Math.abs(h - points[k][2]);
          diffs.push(d);
          worst.push({ k, lon: points[k][0], lat: points[k][1], bake: points[k][2], cesium: h, diff: d, level: result.levels[k] });
          if (result.levels[k] !== finest) failures.push(`point ${k}: sampled at level ${result.levels[k]}, not the finest ${finest}`);
        });
        worst.sort((a, b) => b.diff - a.diff);
        const max = Math.max(...diffs);
        const mean = diffs.reduce((a, b) => a + b, 0) / diffs.length;
        if (!(max <= maxDiff)) failures.push(`largest height difference ${max.toFixed(3)} m > ${maxDiff} m (${JSON.stringify(worst[0])})`);
        summary = { ...summary, maxDiffM: max, meanDiffM: mean, worst: worst.slice(0, 3), sampleMs: result.sampleMs,
                    viewSettleMs: result.viewSettleMs, screenshot: out };
      }
      if (problems.length) summary.problems = problems;
      console.log(JSON.stringify(summary, null, 2));
      failures.push(...problems);
      for (const f of failures) console.error(`cesium_terrain: FAIL: ${f}`);
      if (!failures.length)
        console.error(`cesium_terrain: OK (${points.length} points at level ${finest}: max ${summary.maxDiffM.toFixed(3)} m, ` +
                      `mean ${summary.meanDiffM.toFixed(3)} m from the bake's heights)`);
      return failures.length ? 1 : 0;
    });
  } catch (err) {
    console.error(`cesium_terrain: FAIL: ${err.message ?? err}`);
    return 1;
  }
}

main().then((code) => process.exit(code));
