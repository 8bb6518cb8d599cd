// roads_continuous.mjs: what glTF viewers draw of a baked tile, in three.js and in CesiumJS
// (headless Debian chromium, offline): the roads as continuous lines over their terrain, and no
// landmark points.
//
//   node roads_continuous.mjs TILESET_DIR TILE_URI [--min-fraction 0.9] [--height 9000] [--lift M] [--screenshots DIR]
//
// Roads are draped on the very triangles they lie over, so a viewer drawing a line at the
// terrain's own depth gets z-fighting: the terrain wins some of its pixels and the road reads as
// a dotted line. The tile lifts its road nodes for display (schemas/tile-format.md, "Display").
// roads_page.html looks straight down at the tile (from --height metres above its box centre,
// 60 degrees over 768 pixels: the whole tile at the default, 13.5 m a pixel) and renders it whole and its roads alone; at
// least --min-fraction of the pixels the roads cover alone must show the road colour in the
// whole render too (tunnels, under the terrain, keep it a little below 1).
// Landmarks are data for the runtime, not for the eye: with the terrain and road nodes hidden,
// the default scene must draw nothing (0 pixels), and three.js must find no Points in it.
//
// three.js loads the tile as it is (hiding nodes by their mesh names); CesiumJS loads it as a
// one-tile tileset (the tile's absolute transform from TILESET_DIR/tileset.json), and the roads
// alone and the rest from copies of the tile whose terrain (and road) nodes have no mesh.
// --lift M replaces the road nodes' display lift (metres) in every copy, to measure its effect.
// --screenshots DIR writes the whole renders as PNGs. Prints one JSON object; exits 1 on a
// failure; a watchdog ends everything after ROADS_TIMEOUT_MS (default 300 s).
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { fileURLToPath } from 'node:url';
import { openBrowser } from './browser.mjs';

const HERE = path.dirname(fileURLToPath(import.meta.url));
const TIMEOUT_MS = Number(process.env.ROADS_TIMEOUT_MS) || 300_000;

function usage(msg) {
  if (msg) console.error(`roads_continuous: ${msg}`);
  console.error('usage: node roads_continuous.mjs TILESET_DIR TILE_URI [--min-fraction F] [--height M] [--lift M] [--screenshots DIR]');
  process.exit(2);
}

// Column-major 4x4 product a * b.
function multiply(a, b) {
  const c = new Array(16).fill(0);
  for (let col = 0; col < 4; ++col)
    for (let row = 0; row < 4; ++row)
      for (let k = 0; k < 4; ++k) c[col * 4 + row] += a[k * 4 + row] * b[col * 4 + k];
  return c;
}

// The tileset tree's node holding `uri`, with its transform composed from the root.
function findTile(node, uri, parent = [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]) {
  const transform = node.transform ? multiply(parent, node.transform) : parent;
  if (node.content?.uri === uri) return { node, transform };
  for (const c of node.children ?? []) {
    const found = findTile(c, uri, transform);
    if (found) return found;
  }
  return null;
}

// A GLB with its JSON changed by `edit`.
function editGlb(bytes, edit) {
  const jsonLength = bytes.readUInt32LE(12);
  const json = JSON.parse(bytes.subarray(20, 20 + jsonLength).toString('utf8'));
  const rest = bytes.subarray(20 + jsonLength);
  edit(json);
  let text = Buffer.from(JSON.stringify(json), 'utf8');
  text = Buffer.concat([text, Buffer.alloc((4 - (text.length % 4)) % 4, 0x20)]);
  const header = Buffer.alloc(20);
  header.writeUInt32LE(0x46546c67, 0);  // glTF
  header.writeUInt32LE(2, 4);
  header.writeUInt32LE(20 + text.length + rest.length, 8);
  header.writeUInt32LE(text.length, 12);
  header.writeUInt32LE(0x4e4f534a, 16);  // JSON
  return Buffer.concat([header, text, rest]);
}

// What a node draws, by its mesh's name (schemas/tile-format.md): terrain, roads or other.
const kind = (json, node) => {
  const name = json.meshes?.[node.mesh]?.name ?? '';
  return name === 'terrain' ? 'terrain' : name.startsWith('roads_') ? 'roads' : 'other';
};

function parseArgs(argv) {
  const args = [...argv];
  const options = { minFraction: 0.9, lift: null, height: 9000, screenshots: null };
  for (const [flag, key, parse] of [['--min-fraction', 'minFraction', Number], ['--lift', 'lift', Number],
                                    ['--height', 'height', Number], ['--screenshots', 'screenshots', String]]) {
    const i = args.indexOf(flag);
    if (i < 0) continue;
    if (i + 1 >= args.length) usage(`${flag} needs a value`);
    options[key] = parse(args[i + 1]);
    args.splice(i, 2);
  }
  if (!(options.minFraction >= 0 && options.minFraction <= 1)) usage('--min-fraction must be in [0, 1]');
  if (options.lift !== null && !Number.isFinite(options.lift)) usage('--lift must be a number of metres');
  if (!(options.height >= 100 && options.height <= 50_000)) usage('--height must be 100 .. 50000 metres');
  if (args.length !== 2) usage();
  return { ...options, dir: path.resolve(args[0]), uri: args[1] };
}

async function main() {
  const { minFraction, lift, height, screenshots, dir, uri } = parseArgs(process.argv.slice(2));
  const tileset = JSON.parse(fs.readFileSync(path.join(dir, 'tileset.json'), 'utf8'));
  const found = findTile(tileset.root, uri);
  if (!found) usage(`${uri} is not in ${dir}/tileset.json`);
  let glb = fs.readFileSync(path.join(dir, uri));
  if (lift !== null)
    glb = editGlb(glb, (json) => {
      for (const n of json.nodes) if (kind(json, n) === 'roads') n.translation = [0, lift, 0];
    });

  // The tile, and one-tile tilesets for CesiumJS: the tile, its roads alone, and what is left
  // without terrain and roads.
  const work = fs.mkdtempSync(path.join(os.tmpdir(), 'clearroute-roads-'));
  fs.writeFileSync(path.join(work, 'tile.glb'), glb);
  const oneTile = (name, drop) => {
    fs.mkdirSync(path.join(work, name));
    fs.writeFileSync(path.join(work, name, 'tile.glb'), editGlb(glb, (json) => {
      for (const n of json.nodes) if (drop.includes(kind(json, n))) delete n.mesh;
    }));
    fs.writeFileSync(path.join(work, name, 'tileset.json'), JSON.stringify({
      // A tileset whose own geometric error is 0 is never drawn (CesiumJS: its screen-space error
      // never exceeds the maximum).
      asset: { version: '1.1' }, geometricError: 1000,
      root: { transform: found.transform, boundingVolume: found.node.boundingVolume, geometricError: 0, refine: 'REPLACE',
              content: { uri: 'tile.glb' } },
    }));
  };
  oneTile('full', []);
  oneTile('roads', ['terrain', 'other']);
  oneTile('other', ['terrain', 'roads']);

  let session = null;
  try {
    session = await openBrowser({ roots: { '/node_modules/': path.join(HERE, 'node_modules'),
                                           '/cesium/': path.join(HERE, 'node_modules', 'cesium', 'Build', 'Cesium'),
                                           '/work/': work },
                                  files: { '/roads_page.html': path.join(HERE, 'roads_page.html'),
                                           '/three_tile.mjs': path.join(HERE, 'three_tile.mjs') },
                                  timeoutMs: TIMEOUT_MS, name: 'roads_continuous' });
    const { page, problems } = session;
    const results = {};
    for (const [viewer, query] of [['three', `viewer=three&height=${height}&tile=/work/tile.glb`],
                                   ['cesium', `viewer=cesium&height=${height}&full=/work/full/tileset.json` +
                                              '&roads=/work/roads/tileset.json&other=/work/other/tileset.json']]) {
      await page.goto(session.url(`/roads_page.html?${query}`), { timeout: 60_000 });
      await page.waitForFunction(() => window.__result, null, { timeout: TIMEOUT_MS / 2, polling: 250 });
      results[viewer] = await page.evaluate(() => { const { png, ...r } = window.__result; return r; });
      if (screenshots && !results[viewer].error) {
        fs.mkdirSync(screenshots, { recursive: true });
        const png = await page.evaluate(() => window.__result.png);
        fs.writeFileSync(path.join(screenshots, `roads_${viewer}.png`), Buffer.from(png.split(',')[1], 'base64'));
      }
    }
    const failures = [];
    for (const [viewer, r] of Object.entries(results)) {
      if (r.error) {
        failures.push(`${viewer}: ${r.error.split('\n')[0]}`);
        continue;
      }
      if (!(r.roadPixels > 2000)) failures.push(`${viewer}: only ${r.roadPixels} road pixels: is the tile without roads?`);
      else if (!(r.fraction >= minFraction))
        failures.push(`${viewer}: ${(100 * r.fraction).toFixed(1)} % of the road pixels show over the terrain (at least ${100 * minFraction} %)`);
      if (r.otherPixels !== 0) failures.push(`${viewer}: ${r.otherPixels} pixels drawn besides the terrain and the roads (landmarks?)`);
      if (r.points !== undefined && r.points !== 0) failures.push(`${viewer}: ${r.points} Points objects in the default scene`);
    }
    failures.push(...problems);
    results.lift = lift;
    results.height = height;
    if (problems.length) results.problems = problems;
    console.log(JSON.stringify(results, null, 2));
    for (const f of failures) console.error(`roads_continuous: FAIL: ${f}`);
    if (!failures.length)
      console.error(`roads_continuous: OK (three.js ${(100 * results.three.fraction).toFixed(1)} %, ` +
                    `CesiumJS ${(100 * results.cesium.fraction).toFixed(1)} % of the road pixels; no landmark drawn)`);
    return failures.length ? 1 : 0;
  } catch (e) {
    console.error(`roads_continuous: FAIL: ${e.message ?? e}`);
    for (const p of session?.problems ?? []) console.error(`  ${p}`);
    return 1;
  } finally {
    await session?.close();
    fs.rmSync(work, { recursive: true, force: true });
  }
}

main().then((code) => process.exit(code));
