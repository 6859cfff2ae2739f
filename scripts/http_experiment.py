#!/usr/bin/python3
"""Streaming over HTTP range requests from nginx against the mocast protocol from mocast-server.

For cow, dance and chicken (encoded as the throttling experiment encodes them, cached in
<build>/experiments/encoded/), serves the files from a real nginx (scripts/nginx_serve.sh) and
from mocast-server on loopback, fetches each with mocast-fetch over both at 4.49 Mbit/s (TCP:
paced by the server; HTTP: paced by the client) and unpaced, and prints side by side:
  - time to the first coarse frame (the base packet in, decoded, every frame ready to draw),
  - time to full quality (the last chunk in and decoded),
  - HTTP requests per stream and their header bytes (request + response), beside the payload,
    without and with frame skipping (k1/k2 = 2/4: a chunk's header, then its lanes).
Median of --runs runs. Every wait is bounded.

Usage: /usr/bin/python3 scripts/http_experiment.py [--build DIR] [--runs N] [--bandwidth 4.49M]
       [--sequences pcow,pdance,chickenCrossing]
"""
import argparse
import json
import os
import shutil
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import netlab  # noqa: E402

REPO = os.path.dirname(HERE)


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_port(port, timeout_s):
    deadline = time.time() + timeout_s
    while time.time() < deadline:
        with socket.socket() as s:
            if s.connect_ex(("127.0.0.1", port)) == 0:
                return True
        time.sleep(0.05)
    return False


class Nginx:
    """nginx serving copies of `files` from a temporary folder (it runs as nobody when root)."""

    def __init__(self, files, workers=1):
        self.dir = tempfile.mkdtemp(prefix="mocast-nginx-")
        os.chmod(self.dir, 0o755)
        root = os.path.join(self.dir, "root")
        os.makedirs(root)
        for f in files:
            shutil.copy(f, root)
        self.port = free_port()
        self.log = open(os.path.join(self.dir, "nginx.out"), "w")
        self.proc = subprocess.Popen(["/bin/sh", os.path.join(HERE, "nginx_serve.sh"), root,
                                      os.path.join(self.dir, "work"), str(self.port), str(workers)],
                                     stdout=self.log, stderr=self.log)
        if not wait_port(self.port, 10):
            self.stop()
            raise SystemExit("nginx did not start (is it installed? scripts/setup.sh)")

    def url(self, name):
        return f"http://127.0.0.1:{self.port}/{name}"

    def pids(self):
        """The master and its workers."""
        out = [self.proc.pid]
        for pid in os.listdir("/proc"):
            if pid.isdigit():
                try:
                    with open(f"/proc/{pid}/stat") as f:
                        fields = f.read().rsplit(")", 1)[1].split()
                    if int(fields[1]) == self.proc.pid:
                        out.append(int(pid))
                except OSError:
                    pass
        return out

    def stop(self):
        self.proc.send_signal(signal.SIGTERM)
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        self.log.close()
        shutil.rmtree(self.dir, ignore_errors=True)


def fetch(fetch_bin, target, bandwidth, log_path, extra=()):
    if os.path.exists(log_path):
        os.remove(log_path)  # this script's own log of an earlier run: mocast-fetch never overwrites one
    cmd = [fetch_bin] + target + ["--log", log_path, "--json"] + list(extra)
    if bandwidth:
        cmd += ["--bandwidth", bandwidth]
    done = subprocess.run(cmd, check=True, timeout=600, capture_output=True, text=True)
    summary = json.loads(done.stdout.strip().splitlines()[-1])
    with open(log_path) as f:
        rows = [line.split(",") for line in f.read().strip().splitlines()[1:]]
    # chunk,arrival_ms,decoded_ms,...
    return float(rows[0][2]), float(rows[-1][2]), summary


def median(vals):
    return statistics.median(vals) if vals else float("nan")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--build", default=os.path.join(REPO, "build"))
    ap.add_argument("--sequences", default="pcow,pdance,chickenCrossing")
    ap.add_argument("--bandwidth", default="4.49M")
    ap.add_argument("--runs", type=int, default=3)
    args = ap.parse_args()
    build = os.path.abspath(args.build)
    server_bin, fetch_bin = netlab.binaries(build)
    names = args.sequences.split(",")
    files = netlab.encoded_files(build, server_bin, names)
    out = os.path.join(build, "experiments")
    with open("/proc/loadavg") as f:
        print(f"load average at start: {' '.join(f.read().split()[:3])} ({os.cpu_count()} cores)")
    proc, endpoint = netlab.start_server([server_bin, "--port", "0", "--quiet"] + files, 600)
    ng = Nginx(files)
    times, overhead = {}, {}
    try:
        for name in names:
            for link in (args.bandwidth, None):
                for transport in ("tcp", "http"):
                    target = [endpoint, name] if transport == "tcp" else [ng.url(name + ".mocast")]
                    runs = [fetch(fetch_bin, target, link, os.path.join(out, f"http-{name}-{transport}-{r}.csv"))
                            for r in range(args.runs)]
                    times[(name, link, transport)] = (median([r[0] for r in runs]), median([r[1] for r in runs]))
                    if transport == "http" and link is None:
                        overhead[(name, "")] = runs[0][2]
            _, _, skip = fetch(fetch_bin, [ng.url(name + ".mocast")], None, os.path.join(out, f"http-{name}-k.csv"),
                               ["--k1", "2", "--k2", "4"])
            overhead[(name, "k1/k2 2/4")] = skip
    finally:
        ng.stop()
        netlab.stop(proc)

    print()
    print(f"Time to the first coarse frame and to full quality, ms (median of {args.runs}; loopback;"
          " TCP paced by mocast-server, HTTP by the client)")
    print(f"{'sequence':<16}{'link':>10}{'first TCP':>11}{'first HTTP':>12}{'full TCP':>10}{'full HTTP':>11}")
    for name in names:
        for link in (args.bandwidth, None):
            t, h = times[(name, link, "tcp")], times[(name, link, "http")]
            print(f"{name:<16}{link or 'unpaced':>10}{t[0]:>11.0f}{h[0]:>12.0f}{t[1]:>10.0f}{h[1]:>11.0f}")
    print()
    print("HTTP requests and header bytes per whole stream (request + response headers)")
    print(f"{'sequence':<16}{'skipping':>11}{'requests':>10}{'headers B':>11}{'payload B':>11}{'bodies B':>10}"
          f"{'overhead':>10}")
    for (name, skipping), s in overhead.items():
        extra = s["header_bytes"] + s["body_bytes"] - s["bytes"]
        print(f"{name:<16}{skipping or 'none':>11}{s['requests']:>10}{s['header_bytes']:>11}{s['bytes']:>11}"
              f"{s['body_bytes']:>10}{100 * extra / s['bytes']:>9.2f}%")
    print("(overhead = headers + body bytes beyond the payload (header probes), over the payload)")
    with open("/proc/loadavg") as f:
        print(f"load average at end: {' '.join(f.read().split()[:3])}")


if __name__ == "__main__":
    main()
