#!/usr/bin/env python3
"""A fault-injecting HTTP server for the HTTP client's tests (tests/runtime/test_fetch.cpp).

    fault_http_server.py --root DIR --port N [--lifetime S] [--parent-pid PID]

Serves the files under DIR on 127.0.0.1:N, with Range support (one "bytes=A-" or "bytes=A-B"
range, 206 and Content-Range; 416 past the end). A request path may start with fault segments,
which apply to .glb files only (every other file is served plainly, so a TileStream can open the
tileset under a faulty prefix):

    status-C          answer status C (404, 500, ...) with a short body
    delay-MS          wait MS milliseconds before answering
    trickle-BPS       send the body at BPS bytes per second (in 10 pieces per second)
    stall             send the headers and then nothing until the client gives up
    truncate-once     the first request for this path sends half of the body, then closes;
                      later ones (a resumed Range request included) are served whole
    truncate-always   every request sends half of what it should, then closes
    norange           ignore Range headers (answer 200 with the whole file)
    length-plus-N     announce a Content-Length N bytes larger than the body, send the body, close
    length-minus-N    announce a Content-Length N bytes smaller than the body (and send only that)
    huge              announce 1 GiB and send zeros until the client hangs up
    huge-unannounced  the same without a Content-Length (the body ends when the connection does)
    redirect-port-P   302 to the same path (faults removed) on 127.0.0.1:P
    redirect-same     302 to the same path (faults removed) on this server
    redirect-scheme-S 302 to S://127.0.0.1:<this port>/<path> (ftp, https, file...)

GET /_stats answers a JSON object {path: {"requests": n, "ranges": m}} of every request so far
(path as requested, faults included). The server stops by itself after --lifetime seconds
(default 300) or once --parent-pid has exited, so a crashed test leaves nothing running.
"""
import argparse
import http.server
import json
import os
import re
import socketserver
import sys
import threading
import time

FAULT = re.compile(r"^(status-\d+|delay-\d+|trickle-\d+|stall|truncate-once|truncate-always|norange|"
                   r"length-plus-\d+|length-minus-\d+|huge|huge-unannounced|redirect-port-\d+|redirect-same|redirect-scheme-[a-z]+)$")

stats_lock = threading.Lock()
stats = {}          # path -> {"requests": n, "ranges": m}
truncated_once = set()


class Handler(http.server.BaseHTTPRequestHandler):
    protocol_version = "HTTP/1.0"  # one request per connection: a truncated body is a closed socket
    root = "."
    lifetime_end = 0.0

    def log_message(self, fmt, *args):  # quiet
        pass

    def do_GET(self):
        path = self.path.split("?", 1)[0]
        rng = self.headers.get("Range")
        with stats_lock:
            s = stats.setdefault(path, {"requests": 0, "ranges": 0})
            s["requests"] += 1
            s["ranges"] += 1 if rng else 0
        if path == "/_stats":
            with stats_lock:
                body = json.dumps(stats).encode()
            return self.plain(200, body, "application/json")

        parts = [p for p in path.split("/") if p]
        faults = []
        while parts and FAULT.match(parts[0]):
            faults.append(parts.pop(0))
        rel = "/".join(parts)
        if not rel.endswith(".glb"):
            faults = []
        full = os.path.realpath(os.path.join(self.root, rel))
        if not full.startswith(os.path.realpath(self.root) + os.sep) or not os.path.isfile(full):
            return self.plain(404, b"not found\n")

        for f in faults:
            if f.startswith("status-"):
                return self.plain(int(f[7:]), b"injected status\n")
            if f.startswith("delay-"):
                self.sleep(int(f[6:]) / 1000.0)
            if f.startswith("redirect-"):
                if f.startswith("redirect-port-"):
                    target = f"http://127.0.0.1:{int(f[14:])}/{rel}"
                elif f == "redirect-same":
                    target = f"/{rel}"
                else:
                    target = f"{f[16:]}://127.0.0.1:{self.server.server_address[1]}/{rel}"
                self.send_response(302)
                self.send_header("Location", target)
                self.send_header("Content-Length", "0")
                self.end_headers()
                return

        with open(full, "rb") as fh:
            data = fh.read()
        total = len(data)
        if "huge" in faults or "huge-unannounced" in faults:
            self.send_response(200)
            if "huge" in faults:
                self.send_header("Content-Length", str(1 << 30))
            self.end_headers()
            zeros = b"\0" * (1 << 16)
            try:
                for _ in range((1 << 30) // len(zeros)):
                    if time.time() > self.lifetime_end:
                        return
                    self.wfile.write(zeros)
            except (BrokenPipeError, ConnectionResetError):
                pass
            return

        status, start, end = 200, 0, total
        if rng and "norange" not in faults:
            m = re.match(r"^bytes=(\d+)-(\d*)$", rng.strip())
            if m:
                start = int(m.group(1))
                end = min(total, int(m.group(2)) + 1) if m.group(2) else total
                if start >= total:
                    self.send_response(416)
                    self.send_header("Content-Range", f"bytes */{total}")
                    self.send_header("Content-Length", "0")
                    self.end_headers()
                    return
                status = 206
        body = data[start:end]
        length = len(body)
        send = body
        for f in faults:
            if f.startswith("length-plus-"):
                length = len(body) + int(f[12:])
            elif f.startswith("length-minus-"):
                length = max(0, len(body) - int(f[13:]))
                send = body[:length]
        if "truncate-always" in faults:
            send = body[: len(body) // 2]
        if "truncate-once" in faults:
            with stats_lock:
                first = path not in truncated_once
                truncated_once.add(path)
            if first:
                send = body[: len(body) // 2]
        self.send_response(status)
        self.send_header("Content-Type", "application/octet-stream")
        self.send_header("Content-Length", str(length))
        self.send_header("Accept-Ranges", "none" if "norange" in faults else "bytes")
        if status == 206:
            self.send_header("Content-Range", f"bytes {start}-{end - 1}/{total}")
        self.end_headers()
        if "stall" in faults:
            self.sleep(self.lifetime_end - time.time())
            return
        rate = None
        for f in faults:
            if f.startswith("trickle-"):
                rate = int(f[8:])
        self.send_paced(send, rate)

    def send_paced(self, data, rate):
        """Writes data, at `rate` bytes per second in pieces every 0.1 s, or at once (rate None)."""
        try:
            if rate is None:
                self.wfile.write(data)
                return
            piece = max(1, rate // 10)
            for at in range(0, len(data), piece):
                if time.time() > self.lifetime_end:
                    return
                self.wfile.write(data[at:at + piece])
                self.wfile.flush()
                time.sleep(0.1)
        except (BrokenPipeError, ConnectionResetError):
            pass

    def sleep(self, seconds):
        end = min(time.time() + max(0.0, seconds), self.lifetime_end)
        while time.time() < end:
            time.sleep(max(0.0, min(0.05, end - time.time())))

    def plain(self, status, body, kind="text/plain"):
        self.send_response(status)
        self.send_header("Content-Type", kind)
        self.send_header("Content-Length", str(len(body)))
        self.end_headers()
        try:
            self.wfile.write(body)
        except (BrokenPipeError, ConnectionResetError):
            pass


class Server(socketserver.ThreadingMixIn, http.server.HTTPServer):
    daemon_threads = True
    allow_reuse_address = True


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--root", required=True)
    ap.add_argument("--port", type=int, required=True)
    ap.add_argument("--lifetime", type=float, default=300.0)
    ap.add_argument("--parent-pid", type=int, default=0)
    args = ap.parse_args()
    Handler.root = os.path.realpath(args.root)
    Handler.lifetime_end = time.time() + args.lifetime
    server = Server(("127.0.0.1", args.port), Handler)

    def watchdog():
        while time.time() < Handler.lifetime_end:
            if args.parent_pid and not os.path.exists(f"/proc/{args.parent_pid}"):
                break
            time.sleep(0.5)
        server.shutdown()

    threading.Thread(target=watchdog, daemon=True).start()
    print(f"listening on 127.0.0.1:{args.port}", flush=True)
    server.serve_forever(poll_interval=0.1)
    server.server_close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
