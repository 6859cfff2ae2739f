#!/usr/bin/python3
"""Load benchmark of mocast-server on loopback.

Starts mocast-server (the built-in sample unless inputs are given), runs mocast-load-bench with
N concurrent throttled clients for a bounded time, and prints what the bench reports (sessions
completed, aggregate throughput, the spread of achieved / capped rate per session) plus the
server's CPU time and memory read from /proc.

Usage: python3 scripts/load_bench.py [--build DIR] [--clients 200] [--seconds 15]
       [--bandwidth 1M] [--threads 2] [inputs...]
"""
import argparse
import os
import signal
import subprocess
import sys
import time

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def cpu_seconds(pid):
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    ticks = os.sysconf("SC_CLK_TCK")
    return (int(fields[11]) + int(fields[12])) / ticks  # utime + stime


def memory_kib(pid):
    out = {}
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            key, _, value = line.partition(":")
            if key in ("VmRSS", "VmHWM"):
                out[key] = int(value.split()[0])
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--build", default=os.path.join(REPO, "build"))
    ap.add_argument("--clients", type=int, default=200)
    ap.add_argument("--seconds", type=float, default=15)
    ap.add_argument("--bandwidth", default="1M")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--name", default="sample")
    ap.add_argument("inputs", nargs="*")
    args = ap.parse_args()
    build = os.path.abspath(args.build)
    server_bin = os.path.join(build, "server", "mocast-server")
    bench_bin = os.path.join(build, "server", "mocast-load-bench")
    for b in (server_bin, bench_bin):
        if not os.path.exists(b):
            raise SystemExit(f"missing {b}: build mocast-server and mocast-load-bench first")

    log_path = os.path.join(build, "load_bench_server.log")
    log = open(log_path, "w")
    server = subprocess.Popen([server_bin, "--port", "0", "--threads", str(args.threads)] + args.inputs,
                              stdout=subprocess.PIPE, stderr=log, text=True)
    deadline = time.time() + 600
    endpoint = None
    while time.time() < deadline and endpoint is None:
        line = server.stdout.readline()
        if line.startswith("listening on "):
            endpoint = line.split()[-1]
        elif server.poll() is not None:
            raise SystemExit(f"mocast-server exited; see {log_path}")
    if endpoint is None:
        server.kill()
        raise SystemExit("mocast-server did not start in time")
    port = endpoint.rsplit(":", 1)[1]
    try:
        cpu0, t0 = cpu_seconds(server.pid), time.time()
        bench = subprocess.run([bench_bin, "--port", port, "--name", args.name, "--clients", str(args.clients),
                                "--seconds", str(args.seconds), "--bandwidth", args.bandwidth],
                               capture_output=True, text=True, timeout=args.seconds + 120)
        cpu1, t1 = cpu_seconds(server.pid), time.time()
        mem = memory_kib(server.pid)
    finally:
        server.send_signal(signal.SIGTERM)
        try:
            server.wait(timeout=10)
        except subprocess.TimeoutExpired:
            server.kill()
    sys.stdout.write(bench.stdout)
    if bench.stderr:
        sys.stderr.write(bench.stderr)
    print(f"server CPU              {cpu1 - cpu0:.2f} s over {t1 - t0:.1f} s wall "
          f"({100 * (cpu1 - cpu0) / (t1 - t0):.0f} % of one core), {args.threads} io threads")
    print(f"server memory           RSS {mem.get('VmRSS', 0) / 1024:.1f} MiB, peak {mem.get('VmHWM', 0) / 1024:.1f} MiB")
    with open(log_path) as f:
        ends = sum(1 for line in f if " end reason=" in line)
    print(f"server log              {ends} 'end' lines in {log_path}")
    sys.exit(bench.returncode)


if __name__ == "__main__":
    main()
