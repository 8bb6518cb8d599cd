// browser.mjs: what the browser tests share: a static file server on loopback and headless Debian
// chromium driven by playwright-core (software WebGL2 through SwiftShader), each started by the
// test itself and always stopped, within a watchdog's time.
//
//   const session = await openBrowser({ roots: { '/': dir }, viewport, timeoutMs, name });
//   ... session.page, session.url('/index.html'), session.problems (console errors, page errors,
//   failed requests) ...
//   await session.close();
//
//   await withBrowser({ routes, viewport, timeoutMs, name }, async (page, { problems, origin, server }) => ...)
//   does the same around one function: `routes` maps URL prefixes ending in '/' to directories
//   and exact paths to files; server.sent counts the bytes served per path (a Map).
//
// Only loopback is reachable: a request anywhere else (Cesium ion, imagery servers) is aborted and
// reported in `problems`.
//
// On timeout or a signal the process exits at once: playwright-core's own exit handler kills the
// browser it launched, ours (registered after it) removes the server and the temporary profile.

import fs from 'node:fs';
import http from 'node:http';
import os from 'node:os';
import path from 'node:path';
import { chromium } from 'playwright-core';

const CHROMIUM = process.env.CHROMIUM || '/usr/bin/chromium';
const MIME = { '.html': 'text/html', '.js': 'text/javascript', '.mjs': 'text/javascript', '.wasm': 'application/wasm',
               '.glb': 'model/gltf-binary', '.json': 'application/json', '.png': 'image/png',
               '.bin': 'application/octet-stream', '.vert': 'text/plain', '.frag': 'text/plain', '.css': 'text/css',
               '.subtree': 'application/octet-stream', '.xml': 'application/xml' };

// Serves the files under each root directory at its URL prefix ('/node_modules/' -> dir), and
// exact paths in `files` ('/page.html' -> file). Nothing else; no directory listings. Counts the
// bytes sent per path in server.sent.
function serve(roots, files) {
  const sent = new Map();
  const server = http.createServer((req, res) => {
    let file = null;
    let pathname = '';
    try {
      pathname = decodeURIComponent(new URL(req.url, 'http://127.0.0.1').pathname);
      if (files[pathname]) file = files[pathname];
      for (const [prefix, root] of Object.entries(roots)) {
        if (file || !pathname.startsWith(prefix)) continue;
        const f = path.resolve(root, '.' + pathname.slice(prefix.length - 1));
        if (f.startsWith(path.resolve(root) + path.sep)) file = f;
      }
    } catch {
      // a malformed URL: 404
    }
    fs.readFile(file ?? '', (err, data) => {
      if (err) {
        res.writeHead(404).end('not found');
        return;
      }
      sent.set(pathname, (sent.get(pathname) ?? 0) + data.length);
      res.writeHead(200, { 'Content-Type': MIME[path.extname(file)] || 'application/octet-stream' }).end(data);
    });
  });
  server.sent = sent;
  return new Promise((resolve, reject) => {
    server.once('error', reject);
    server.listen(0, '127.0.0.1', () => resolve(server));
  });
}

export async function openBrowser({ roots = {}, files = {}, viewport = { width: 1024, height: 768 }, timeoutMs = 55_000,
                                    name = 'browser' }) {
  const profile = fs.mkdtempSync(path.join(os.tmpdir(), `clearroute-${name}-`));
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
  const bail = (code, why) => {
    console.error(`${name}: ${why}`);
    process.exit(code);
  };
  const watchdog = setTimeout(() => bail(124, `timed out after ${timeoutMs / 1000} s`), timeoutMs);
  for (const sig of ['SIGINT', 'SIGTERM', 'SIGHUP']) process.on(sig, () => bail(130, `got ${sig}`));
  process.on('exit', cleanupSync);
  server = await serve(roots, files);
  context = await chromium.launchPersistentContext(profile, {
    executablePath: CHROMIUM,
    headless: true,
    args: ['--no-sandbox', '--disable-gpu', '--disable-background-networking', '--disable-component-update',
           '--disable-sync', '--no-first-run', '--disable-quic'],
    viewport,
    handleSIGINT: false, handleSIGTERM: false, handleSIGHUP: false,
    timeout: 20_000,
  });
  process.off('exit', cleanupSync).on('exit', cleanupSync);  // after playwright's own handler
  const page = context.pages()[0] ?? (await context.newPage());
  const problems = [];
  page.on('pageerror', (e) => problems.push(`page error: ${e.message}`));
  page.on('console', (m) => { if (m.type() === 'error') problems.push(`console: ${m.text()}`); });
  page.on('requestfailed', (r) => problems.push(`request failed: ${r.url()}`));
  page.on('response', (r) => { if (r.status() >= 400) problems.push(`HTTP ${r.status()}: ${r.url()}`); });
  const port = server.address().port;
  const origin = `http://127.0.0.1:${port}`;
  await page.route('**/*', (route) =>
    route.request().url().startsWith(origin)
      ? route.continue()
      : (problems.push(`off-line page asked for ${route.request().url()}`), route.abort()));
  return {
    page,
    problems,
    server,
    url: (p) => `${origin}${p}`,
    async close() {
      clearTimeout(watchdog);
      const closing = context?.close().catch(() => {});
      // Do not hang on a stuck browser: give it 5 s, then go on (exiting kills it).
      await Promise.race([closing, new Promise((r) => setTimeout(r, 5_000).unref())]);
      cleanupSync();
    },
  };
}

export async function withBrowser({ routes, timeoutMs, name, viewport = { width: 1024, height: 768 } }, fn) {
  const roots = {}, files = {};
  for (const [prefix, target] of Object.entries(routes)) (prefix.endsWith('/') ? roots : files)[prefix] = target;
  const session = await openBrowser({ roots, files, viewport, timeoutMs, name });
  try {
    return await fn(session.page, { problems: session.problems, origin: session.url(''), server: session.server });
  } finally {
    await session.close();
  }
}
