// browser.mjs: what every headless-Chromium test here shares.
//
//   startServer(routes)   a static HTTP server on 127.0.0.1 (a free port) serving each URL prefix
//                         of `routes` ({'/prefix/': '/dir' or '/file'}) from its directory or file,
//                         nothing else (paths that leave a directory are refused); it counts the
//                         bytes it sends per URL (server.sent, a Map of pathname -> bytes).
//   withBrowser(opts, fn) runs fn(page, {problems, origin}) in Debian's chromium driven by
//                         playwright-core (headless, no sandbox, software WebGL, no network beyond
//                         loopback, a fresh profile directory), with a watchdog; the browser, the
//                         server and the profile are removed whatever happens, also on a signal.
//                         Page errors, console errors and failed requests are collected in
//                         `problems`. Returns fn's value.
import fs from 'node:fs';
import http from 'node:http';
import os from 'node:os';
import path from 'node:path';
import { chromium } from 'playwright-core';

const CHROMIUM = process.env.CHROMIUM || '/usr/bin/chromium';
const MIME = { '.html': 'text/html', '.js': 'text/javascript', '.mjs': 'text/javascript', '.wasm': 'application/wasm',
               '.glb': 'model/gltf-binary', '.json': 'application/json', '.png': 'image/png', '.css': 'text/css',
               '.subtree': 'application/octet-stream', '.xml': 'application/xml' };

export function startServer(routes) {
  const sent = new Map();
  const server = http.createServer((req, res) => {
    let file = null;
    let pathname = '';
    try {
      pathname = decodeURIComponent(new URL(req.url, 'http://127.0.0.1').pathname);
    } catch {
      // malformed URL: 404
    }
    for (const [prefix, root] of Object.entries(routes)) {
      if (prefix.endsWith('/') && pathname.startsWith(prefix)) {
        const f = path.resolve(root, '.' + pathname.slice(prefix.length - 1));
        if (f.startsWith(root + path.sep)) file = f;
      } else if (pathname === prefix) {
        file = root;
      }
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

export async function withBrowser({ routes, timeoutMs, name, viewport = { width: 1024, height: 768 } }, fn) {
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
  // On timeout or signal: exit right away. playwright-core's own 'exit' handler SIGKILLs the
  // browser it launched; ours (moved behind it once the browser is up, so it runs after that one)
  // removes the server and profile.
  const bail = (code, why) => {
    console.error(`${name}: ${why}`);
    process.exit(code);
  };
  const watchdog = setTimeout(() => bail(124, `timed out after ${timeoutMs / 1000} s`), timeoutMs);
  for (const sig of ['SIGINT', 'SIGTERM', 'SIGHUP']) process.on(sig, () => bail(130, `got ${sig}`));
  const problems = [];
  try {
    process.on('exit', cleanupSync);
    server = await startServer(routes);
    context = await chromium.launchPersistentContext(profile, {
      executablePath: CHROMIUM,
      headless: true,
      args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-background-networking', '--disable-component-update',
             '--disable-sync', '--no-first-run', '--disable-quic'],
      viewport,
      handleSIGINT: false, handleSIGTERM: false, handleSIGHUP: false,
      timeout: 30_000,
    });
    process.off('exit', cleanupSync).on('exit', cleanupSync);
    const page = context.pages()[0] ?? (await context.newPage());
    page.on('pageerror', (e) => problems.push(`page error: ${e.message}`));
    page.on('console', (m) => { if (m.type() === 'error') problems.push(`console: ${m.text()}`); });
    page.on('requestfailed', (r) => problems.push(`request failed: ${r.url()}`));
    // Only loopback: anything else (Cesium ion, imagery servers) is a failure, not a download.
    const origin = `http://127.0.0.1:${server.address().port}`;
    await page.route('**/*', (route) =>
      route.request().url().startsWith(origin) ? route.continue() : (problems.push(`off-line page asked for ${route.request().url()}`), route.abort()));
    return await fn(page, { problems, origin, server });
  } finally {
    clearTimeout(watchdog);
    const closing = context?.close().catch(() => {});
    // Do not hang on a stuck browser: give it 5 s, then exit (and kill it).
    await Promise.race([closing, new Promise((r) => setTimeout(r, 5_000).unref())]);
    cleanupSync();
  }
}
