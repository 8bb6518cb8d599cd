// web_player_test.mjs: the page clearroute-drive --export-web writes, in headless chromium.
//
//   node web_player_test.mjs WEB_DIR CPU_FRAMES_DIR OUT_DIR --frames I,J,K [--mean-max L] [--edge-mean-max E]
//        [--differing-max F]
//
// WEB_DIR is the export of a `--mode both` drive whose CPU reference frames (perspective left,
// occlusion-free right) are in CPU_FRAMES_DIR. The page is served from WEB_DIR on loopback by this
// script (nothing else is reachable: it must work offline) and opened in chromium (software WebGL2,
// SwiftShader). Checks:
//   1. it loads and plays with no console error, page error or failed request;
//   2. at each given frame, in both views, the canvas read back against the CPU reference frame:
//      the mean absolute difference per channel (0..255) at most --mean-max over the pixels away
//      from edges, at most --edge-mean-max over all pixels, and at most a fraction --differing-max
//      of the pixels differing at all (a missing car or a shifted line moves few pixels). A pixel is an edge when its 3 x 3
//      neighbourhood in the CPU frame holds two 4-neighbours more than 48 apart (summed over the
//      channels): silhouettes against the sky or a farther slope, and the borders of lines and the
//      car, where a rasteriser's rounding moves a boundary by a pixel;
//   3. the page's own route-visible fraction (measured on its depth pass) within 1 percentage point
//      of metrics.json in every checked frame and view;
//   4. the player's controls: play advances the frames, pause stops them, the scrub bar and the
//      chart move to a frame, and each view mode draws.
// Writes OUT_DIR/frame_NNNNN.png (CPU | page | difference x 8, masked pixels blue, one row per
// view). Prints one line per frame and view with the numbers. A watchdog ends everything after
// WEB_TEST_TIMEOUT_MS (default 240 s); the server, the browser and its profile are always removed.

import fs from 'node:fs';
import path from 'node:path';
import { openBrowser } from './browser.mjs';
import { readPng, writePng } from './png.mjs';

const VISIBLE_PP_MAX = 1;  // percentage points
const EDGE_JUMP = 48;      // summed over RGB, between 4-neighbours of the CPU frame

function usage(message) {
  if (message) console.error(message);
  console.error('usage: node web_player_test.mjs WEB_DIR CPU_FRAMES_DIR OUT_DIR --frames I,J,K [--mean-max L] ' +
                '[--edge-mean-max E] [--differing-max F]');
  process.exit(2);
}

function option(args, name, fallback) {
  const i = args.indexOf(name);
  if (i < 0) return fallback;
  const v = args[i + 1];
  args.splice(i, 2);
  return v;
}

// Edge mask of an RGB image (1: masked), as described above.
function edgeMask({ width, height, rgb }) {
  const jump = (a, b) => Math.abs(rgb[3 * a] - rgb[3 * b]) + Math.abs(rgb[3 * a + 1] - rgb[3 * b + 1]) +
                         Math.abs(rgb[3 * a + 2] - rgb[3 * b + 2]) > EDGE_JUMP;
  const edge = new Uint8Array(width * height);
  for (let y = 0; y < height; y++)
    for (let x = 0; x < width; x++) {
      const i = y * width + x;
      if ((x + 1 < width && jump(i, i + 1)) || (y + 1 < height && jump(i, i + width))) edge[i] = 1;
    }
  const mask = new Uint8Array(width * height);
  for (let y = 0; y < height; y++)
    for (let x = 0; x < width; x++) {
      let any = 0;
      for (let dy = -1; dy <= 1 && !any; dy++)
        for (let dx = -1; dx <= 1 && !any; dx++) {
          const i = x + dx, j = y + dy;
          if (i >= 0 && j >= 0 && i < width && j < height && edge[j * width + i]) any = 1;
        }
      mask[y * width + x] = any;
    }
  return mask;
}

// The left or right half of a side-by-side frame.
function half(image, right) {
  const w = image.width / 2, out = new Uint8Array(w * image.height * 3);
  for (let y = 0; y < image.height; y++)
    out.set(image.rgb.subarray(3 * (y * image.width + (right ? w : 0)), 3 * (y * image.width + (right ? w : 0) + w)), 3 * w * y);
  return { width: w, height: image.height, rgb: out };
}

function compare(cpu, page) {
  const mask = edgeMask(cpu), n = cpu.width * cpu.height, diff = new Uint8Array(3 * n);
  let all = 0, away = 0, awayCount = 0, differing = 0, awayMax = 0, byOne = 0;
  for (let i = 0; i < n; i++) {
    let d = 0, largest = 0;
    for (let c = 0; c < 3; c++) {
      const e = Math.abs(cpu.rgb[3 * i + c] - page.rgb[3 * i + c]);
      d += e;
      largest = Math.max(largest, e);
      diff[3 * i + c] = Math.min(255, 8 * e);
    }
    all += d;
    differing += d > 0 ? 1 : 0;
    byOne += largest === 1 ? 1 : 0;
    if (mask[i]) diff.set([0, 0, Math.max(96, diff[3 * i + 2])], 3 * i);
    else away += d, awayCount++, awayMax = Math.max(awayMax, largest);
  }
  return { meanAll: all / (3 * n), meanAway: away / (3 * Math.max(1, awayCount)), masked: 1 - awayCount / n,
           differing: differing / n, byOne: differing > 0 ? byOne / differing : 1, awayMax, diff };
}

// Panels side by side and rows stacked: rows of equally sized RGB images.
function panels(rows) {
  const w = rows[0][0].width, h = rows[0][0].height, cols = rows[0].length;
  const out = { width: w * cols, height: h * rows.length, rgb: new Uint8Array(3 * w * cols * h * rows.length) };
  rows.forEach((row, r) => row.forEach((img, c) => {
    for (let y = 0; y < h; y++) out.rgb.set(img.rgb.subarray(3 * w * y, 3 * w * (y + 1)), 3 * ((r * h + y) * w * cols + c * w));
  }));
  return out;
}

async function main() {
  const args = process.argv.slice(2);
  const frames = (option(args, '--frames', '') || '').split(',').filter(Boolean).map(Number);
  const meanMax = Number(option(args, '--mean-max', '1'));
  const edgeMeanMax = Number(option(args, '--edge-mean-max', '4'));
  const differingMax = Number(option(args, '--differing-max', '0.05'));
  if (args.length !== 3 || !frames.length || frames.some((f) => !Number.isInteger(f) || f < 0)) usage();
  const [webDir, cpuDir, outDir] = args.map((a) => path.resolve(a));
  if (!fs.existsSync(path.join(webDir, 'index.html'))) usage(`${webDir}: no index.html`);
  fs.mkdirSync(outDir, { recursive: true });
  const metrics = JSON.parse(fs.readFileSync(path.join(webDir, 'metrics.json'), 'utf8'));
  const failures = [];
  let session = null;
  try {
    session = await openBrowser({ roots: { '/': webDir }, viewport: { width: 1400, height: 900 },
                                  timeoutMs: Number(process.env.WEB_TEST_TIMEOUT_MS) || 240_000, name: 'web_player' });
    const { page } = session;
    const t0 = Date.now();
    await page.goto(session.url('/index.html'), { timeout: 30_000 });
    await page.waitForFunction(() => window.player, null, { timeout: 60_000 });
    const drive = await page.evaluate(async () => (await window.player).drive);
    console.log(`web_player: page ready in ${((Date.now() - t0) / 1000).toFixed(1)} s: ${drive.frames} frames, ` +
                `${drive.tiles.length} tiles, views ${drive.views.join(', ')}, ${drive.width} x ${drive.height}`);
    if (drive.views.length !== 2) failures.push(`the export has views ${drive.views}, the test needs both`);

    for (const f of frames) {
      if (f >= drive.frames) {
        failures.push(`frame ${f}: the drive has ${drive.frames} frames`);
        continue;
      }
      const result = await page.evaluate(async (i) => (await window.player).show(i, 'both'), f);
      const cpu = readPng(fs.readFileSync(path.join(cpuDir, `${String(f).padStart(5, '0')}.png`)));
      const rows = [];
      for (const [name, key, right] of [['perspective', 'perspective', false], ['occlusion-free', 'occlusion_free', true]]) {
        const v = result.views[name];
        const rgb = Buffer.from(await page.evaluate(async (x) => (await window.player).pixels(x), v.x), 'base64');
        const shown = { width: drive.width, height: drive.height, rgb: new Uint8Array(rgb) };
        const reference = half(cpu, right);
        const c = compare(reference, shown);
        const expected = metrics.frames[f][key].route_visible_fraction;
        const pp = 100 * Math.abs(v.visibleFraction - expected);
        console.log(`web_player: frame ${f} ${name}: visible ${(100 * v.visibleFraction).toFixed(2)} % of ${v.samples} ` +
                    `samples (metrics.json ${(100 * expected).toFixed(2)} %, ${pp.toFixed(2)} pp); mean |difference| ` +
                    `${c.meanAway.toFixed(4)} / 255 away from edges (${(100 * c.masked).toFixed(1)} % masked), ` +
                    `${c.meanAll.toFixed(4)} / 255 over all pixels; ${(100 * c.differing).toFixed(2)} % of pixels differ, ` +
                    `${(100 * c.byOne).toFixed(1)} % of those by one level; largest away from edges ${c.awayMax}`);
        if (!(pp <= VISIBLE_PP_MAX)) failures.push(`frame ${f} ${name}: visible fraction ${pp.toFixed(2)} pp from metrics.json`);
        if (!(c.meanAway <= meanMax)) failures.push(`frame ${f} ${name}: mean difference ${c.meanAway.toFixed(3)} > ${meanMax} away from edges`);
        if (!(c.meanAll <= edgeMeanMax)) failures.push(`frame ${f} ${name}: mean difference ${c.meanAll.toFixed(3)} > ${edgeMeanMax} over all pixels`);
        if (!(c.differing <= differingMax)) failures.push(`frame ${f} ${name}: ${(100 * c.differing).toFixed(2)} % of the pixels differ`);
        rows.push([reference, shown, { width: drive.width, height: drive.height, rgb: c.diff }]);
      }
      fs.writeFileSync(path.join(outDir, `frame_${String(f).padStart(5, '0')}.png`), writePng(panels(rows)));
    }

    // The controls: the scrub bar and the chart go to a frame, play advances, pause stops, each view draws.
    const last = drive.frames - 1;
    const at = async () => page.evaluate(async () => (await window.player).shown.frame);
    const settle = async () => page.waitForTimeout(1500);
    await page.locator('#scrub').fill(String(last));
    await settle();
    if ((await at()) !== last) failures.push(`the scrub bar did not go to frame ${last} (at ${await at()})`);
    const box = await page.locator('#chart').boundingBox();
    await page.mouse.click(box.x + 28 + 1, box.y + box.height / 2);  // the chart's first frame
    await settle();
    if ((await at()) !== 0) failures.push(`a click on the chart's start did not go to frame 0 (at ${await at()})`);
    await page.click('#play');
    await page.waitForTimeout(4000);
    await page.click('#play');
    await settle();
    const paused = await at();
    await settle();
    if (!(paused > 0)) failures.push('play did not advance the drive');
    if ((await at()) !== paused) failures.push(`pause did not stop the drive (${paused} then ${await at()})`);
    for (const mode of ['perspective', 'occlusion-free', 'both']) {
      await page.selectOption('#view', mode);
      await settle();
      const views = await page.evaluate(async () => Object.keys((await window.player).shown.views));
      const want = mode === 'both' ? ['perspective', 'occlusion-free'] : [mode];
      if (views.join() !== want.join()) failures.push(`view ${mode} drew ${views.join(', ')}`);
    }
    await page.screenshot({ path: path.join(outDir, 'page.png'), fullPage: true });
    failures.push(...session.problems);
  } catch (e) {
    failures.push(`${e.message ?? e}`);
    failures.push(...(session?.problems ?? []));
  } finally {
    await session?.close();
  }
  for (const f of failures) console.error(`web_player: FAIL: ${f}`);
  if (!failures.length) console.error(`web_player: OK (${frames.length} frames in both views; panels in ${outDir})`);
  return failures.length ? 1 : 0;
}

main().then((code) => process.exit(code));
