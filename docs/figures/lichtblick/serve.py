#!/usr/bin/env python3
"""Static file server for the Lichtblick build + recording, on 127.0.0.1 only.

Why not plain `python3 -m http.server`: Lichtblick's remote-file source (BrowserHttpReader)
requires `Accept-Ranges: bytes` and HTTP Range requests, which http.server lacks.
Usage: python3 serve.py DIR [PORT]
"""
import http.server, os, re, sys, functools

class RangeHandler(http.server.SimpleHTTPRequestHandler):
    def end_headers(self):
        self.send_header("Accept-Ranges", "bytes")
        self.send_header("Cross-Origin-Opener-Policy", "same-origin")
        self.send_header("Cross-Origin-Embedder-Policy", "credentialless")
        self.send_header("Cache-Control", "no-store")
        super().end_headers()

    def send_head(self):
        rng = self.headers.get("Range")
        path = self.translate_path(self.path)
        if not rng or os.path.isdir(path):
            return super().send_head()
        m = re.match(r"bytes=(\d*)-(\d*)$", rng.strip())
        try:
            f = open(path, "rb")
        except OSError:
            self.send_error(404)
            return None
        size = os.fstat(f.fileno()).st_size
        if not m:
            f.close(); self.send_error(416); return None
        a, b = m.groups()
        if a == "":
            start, end = max(0, size - int(b)), size - 1
        else:
            start = int(a); end = min(int(b), size - 1) if b else size - 1
        if start > end or start >= size:
            f.close()
            self.send_response(416); self.send_header("Content-Range", f"bytes */{size}"); self.end_headers()
            return None
        self.send_response(206)
        self.send_header("Content-Type", self.guess_type(path))
        self.send_header("Content-Range", f"bytes {start}-{end}/{size}")
        self.send_header("Content-Length", str(end - start + 1))
        self.end_headers()
        f.seek(start)
        self._remaining = end - start + 1
        return f

    def copyfile(self, source, outputfile):
        rem = getattr(self, "_remaining", None)
        if rem is None:
            return super().copyfile(source, outputfile)
        while rem > 0:
            buf = source.read(min(65536, rem))
            if not buf: break
            outputfile.write(buf); rem -= len(buf)
        self._remaining = None

    def log_message(self, fmt, *args):
        sys.stderr.write("%s %s\n" % (self.headers.get("Range", "-") if hasattr(self, "headers") else "-", fmt % args))

if __name__ == "__main__":
    d = sys.argv[1]; port = int(sys.argv[2]) if len(sys.argv) > 2 else 8080
    RangeHandler.extensions_map.update({".wasm": "application/wasm", ".js": "text/javascript", ".mcap": "application/octet-stream"})
    srv = http.server.ThreadingHTTPServer(("127.0.0.1", port), functools.partial(RangeHandler, directory=d))
    print(f"serving {d} on http://127.0.0.1:{port}", flush=True)
    srv.serve_forever()
