#!/usr/bin/python3
"""Many concurrent clients against one nginx (HTTP range requests) and against one mocast-server
(the mocast protocol), the same file, the same client code (mocast-stream-load), one after the
other: sessions completed, failures, payload throughput and the CPU of the serving process
(nginx: master and workers; mocast-server: the process).

Usage: /usr/bin/python3 scripts/http_load.py [--build DIR] [--clients 500] [--seconds 10]
       [--bandwidth 1M] [--sequence pcow] [--workers 2]
The file is encoded once as the other experiments encode it (netlab.encoded_files, cached).
Exits 2 when a program is not built or a server does not start.
"""
import argparse
import os
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import netlab  # noqa: E402
from http_experiment import Nginx  # noqa: E402

REPO = os.path.dirname(HERE)
TICKS = os.sysconf("SC_CLK_TCK")


def cpu_seconds(pids):
    total = 0
    for pid in pids:
        try:
            with open(f"/proc/{pid}/stat") as f:
                fields = f.read().rsplit(")", 1)[1].split()
            total += int(fields[11]) + int(fields[12])
        except OSError:
            pass
    return total / TICKS


def run_load(load_bin, target, args, pids_fn):
    cpu0, t0 = cpu_seconds(pids_fn()), time.time()
    done = subprocess.run([load_bin] + target + ["--clients", str(args.clients), "--seconds", str(args.seconds),
                                                 "--bandwidth", args.bandwidth],
                          capture_output=True, text=True, timeout=args.seconds + 180)
    cpu1, t1 = cpu_seconds(pids_fn()), time.time()
    stats = {}
    for line in done.stdout.splitlines():
        key, _, value = line.partition("  ")
        stats[key.strip()] = value.strip()
    return stats, cpu1 - cpu0, t1 - t0, done


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--build", default=os.path.join(REPO, "build"))
    ap.add_argument("--clients", type=int, default=500)
    ap.add_argument("--seconds", type=float, default=10)
    ap.add_argument("--bandwidth", default="1M")
    ap.add_argument("--sequence", default="pcow")
    ap.add_argument("--workers", type=int, default=2, help="nginx workers and mocast-server io threads")
    args = ap.parse_args()
    build = os.path.abspath(args.build)
    server_bin = netlab.program(build, "server/mocast-server")
    load_bin = netlab.program(build, "client/mocast-stream-load")
    [path] = netlab.encoded_files(build, server_bin, [args.sequence])
    with open("/proc/loadavg") as f:
        print(f"load average at start: {' '.join(f.read().split()[:3])} ({os.cpu_count()} cores)")
    results = {}
    ng = Nginx([path], workers=args.workers)
    try:
        results["nginx (HTTP ranges)"] = run_load(load_bin, ["--url", ng.url(os.path.basename(path))], args, ng.pids)
    finally:
        ng.stop()
    # All clients come from one loopback address: the per-address limit is lifted.
    proc, endpoint = netlab.start_server([server_bin, "--port", "0", "--quiet", "--threads", str(args.workers),
                                          "--max-per-address", "0", path], 60, stderr=subprocess.DEVNULL)
    try:
        port = endpoint.rsplit(":", 1)[1]
        results["mocast-server (TCP)"] = run_load(load_bin, ["--port", port, "--name", args.sequence], args,
                                                  lambda: [proc.pid])
    finally:
        netlab.stop(proc)

    print()
    print(f"{args.clients} concurrent clients, {args.bandwidth}bit/s each, {args.seconds:.0f} s, {args.sequence} "
          f"({os.path.getsize(path)} bytes), {args.workers} nginx workers / mocast-server io threads")
    keys = ["sessions completed", "sessions failed", "aggregate throughput", "requests"]
    print(f"{'':<24}" + "".join(f"{k:>44}" for k in results))
    for k in keys:
        print(f"{k:<24}" + "".join(f"{r[0].get(k, '-'):>44}" for r in results.values()))
    print(f"{'serving CPU':<24}" + "".join(f"{f'{c:.2f} s ({100 * c / w:.0f} % of a core)':>44}"
                                          for _, c, w, _ in results.values()))
    for name, (stats, _, _, done) in results.items():
        if "first failure" in stats:
            print(f"{name}: first failure: {stats['first failure']}")
        if done.returncode not in (0, 2):
            print(f"{name}: mocast-stream-load exited {done.returncode}: {done.stderr.strip()[:300]}")
    with open("/proc/loadavg") as f:
        print(f"load average at end: {' '.join(f.read().split()[:3])}")


if __name__ == "__main__":
    main()
