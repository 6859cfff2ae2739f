#!/usr/bin/python3
"""Load benchmark of mocast-server on loopback: many concurrent throttled sessions.

Starts mocast-server (the built-in sample unless inputs are given; encoded once and cached in
<build>/experiments/encoded/), runs mocast-load-bench (client/async_session.h sessions on a few
threads) with N concurrent throttled sessions for a bounded time, and prints what the generator
reports (sessions completed, failures, aggregate throughput, the achieved/cap distribution, its
own CPU and memory) with the server's CPU and RSS read from /proc, the check against the targets
(achieved/cap median >= 0.95, p10 >= 0.9, no failures), and where this machine's limits lie:
file descriptors (one per session on each side), memory (server RSS per session against
MemAvailable) and CPU (server CPU per session against its io threads).

The ulimit -n both processes need (sessions + 256) is set by the script, raising the hard limit
when running as root; without the right to do so it says what to run and exits 2.
--ladder 2500,5000,10000,... runs one step per count on the same server and reports the first
count that misses the targets, and why.

Usage: /usr/bin/python3 scripts/load_bench.py [--build DIR] [--clients 200] [--seconds 15]
       [--bandwidth 1M] [--spread 0.5] [--threads 2] [--generator-threads 1] [--sources 0]
       [--ladder N,N,...] [--name sample] [inputs...]
The C10k run (README):  scripts/load_bench.py --ladder 2500,5000,10000 --seconds 30 --bandwidth 32k
"""
import argparse
import json
import os
import resource
import subprocess
import sys
import threading
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import netlab  # noqa: E402

FD_RESERVE = 256  # descriptors besides the sessions: files, the listener, epoll, timers, threads


def cpu_seconds(pid):
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")  # utime + stime


def status_kib(pid, key):
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith(key + ":"):
                return int(line.split()[1])
    return 0


def sched_seconds(pid):
    """(seconds run on a CPU, seconds runnable but waiting for one) summed over the process's
    threads (/proc/PID/task/*/schedstat): the wait is what the machine's other load costs it."""
    run = wait = 0
    try:
        tasks = os.listdir(f"/proc/{pid}/task")
    except OSError:
        return None
    for t in tasks:
        try:
            with open(f"/proc/{pid}/task/{t}/schedstat") as f:
                fields = f.read().split()
            run += int(fields[0])
            wait += int(fields[1])
        except (OSError, IndexError, ValueError):
            pass
    return run / 1e9, wait / 1e9


def mem_available_kib():
    with open("/proc/meminfo") as f:
        for line in f:
            if line.startswith("MemAvailable:"):
                return int(line.split()[1])
    return 0


def fd_limit_for(n):
    """Makes RLIMIT_NOFILE at least n for this process and its children; returns (soft, hard)."""
    soft, hard = resource.getrlimit(resource.RLIMIT_NOFILE)
    if soft >= n:
        return soft, hard
    if hard < n:
        try:
            resource.setrlimit(resource.RLIMIT_NOFILE, (n, n))
            return n, n
        except (ValueError, OSError):
            print(f"load_bench: {n} sessions need ulimit -n {n}, but the hard limit is {hard} and this process may "
                  f"not raise it (that takes root with CAP_SYS_RESOURCE: ulimit -Hn {n}); at most {hard - FD_RESERVE} "
                  f"sessions here", file=sys.stderr)
            sys.exit(2)
    resource.setrlimit(resource.RLIMIT_NOFILE, (n, hard))
    return n, hard


class Sampler:
    """Peak RSS and CPU of a process while a step runs, and how loaded the machine is: the load
    average at the start and end, and how late a 20 ms sleep of this (otherwise idle) thread
    wakes up (on an idle machine well under 1 ms; on a shared one it is the scheduling delay
    every timer of the server and the generator meets too)."""

    PERIOD = 0.02

    def __init__(self, pid):
        self.pid = pid
        self.peak_rss = 0
        self.lateness = []
        self.generator = None  # (pid, first schedstat, latest schedstat) once watch() is called
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _run(self):
        n = 0
        while True:
            t = time.monotonic()
            if self._stop.wait(self.PERIOD):
                return
            self.lateness.append(time.monotonic() - t - self.PERIOD)
            n += 1
            if n % 25 == 0:
                if self.generator:
                    # Once the generator exits its threads' counters are gone: keep the last
                    # reading taken while it ran (they only grow).
                    latest = sched_seconds(self.generator[0])
                    if latest and latest[0] >= self.generator[2][0]:
                        self.generator[2] = latest
                try:
                    self.peak_rss = max(self.peak_rss, status_kib(self.pid, "VmRSS"))
                except OSError:
                    return

    def watch(self, pid):
        """Also follows the scheduling of a second process (the generator) until it ends."""
        first = sched_seconds(pid) or (0.0, 0.0)
        self.generator = [pid, first, first]

    def waits(self):
        """{process: (run s, wait s)} over the step."""
        out = {}
        if self.sched0 and self.sched1:
            out["server"] = (self.sched1[0] - self.sched0[0], self.sched1[1] - self.sched0[1])
        if self.generator:
            _, a, b = self.generator
            out["generator"] = (b[0] - a[0], b[1] - a[1])
        return out

    def __enter__(self):
        self.load0 = os.getloadavg()[0]
        self.cpu0, self.t0 = cpu_seconds(self.pid), time.time()
        self.sched0 = sched_seconds(self.pid)
        self._thread.start()
        return self

    def __exit__(self, *exc):
        self._stop.set()
        self._thread.join()
        self.cpu = cpu_seconds(self.pid) - self.cpu0
        self.sched1 = sched_seconds(self.pid)
        self.wall = time.time() - self.t0
        self.load1 = os.getloadavg()[0]
        return False

    def late_ms(self, q):
        v = sorted(self.lateness)
        return 1000 * v[min(len(v) - 1, int(q * len(v)))] if v else 0.0


def sample_file(build, server_bin):
    """The built-in sample, encoded once by the server (--save) and cached."""
    enc = os.path.join(build, "experiments", "encoded")
    path = os.path.join(enc, "sample.mocast")
    if not os.path.exists(path) or os.path.getmtime(path) < os.path.getmtime(server_bin):
        os.makedirs(enc, exist_ok=True)
        if os.path.exists(path):
            os.remove(path)
        proc, _ = netlab.start_server([server_bin, "--port", "0", "--quiet", "--save", enc], 600)
        netlab.stop(proc)
    return path


def run_step(args, bench_bin, port, clients, server_pid, idle_rss):
    cmd = [bench_bin, "--port", port, "--name", args.name, "--clients", str(clients), "--seconds", str(args.seconds),
           "--bandwidth", args.bandwidth, "--spread", str(args.spread), "--threads", str(args.generator_threads),
           "--sources", str(args.sources), "--grace", str(args.grace), "--json"]
    with Sampler(server_pid) as s:
        gen = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        s.watch(gen.pid)
        try:
            out, err = gen.communicate(timeout=args.seconds + args.grace + 120)
        except subprocess.TimeoutExpired:
            gen.kill()
            out, err = gen.communicate()
    if not out.strip():
        print(f"load_bench: mocast-load-bench failed ({gen.returncode}): {err.strip()}", file=sys.stderr)
        sys.exit(2)
    res = json.loads(out)
    res["server_cpu_s"] = s.cpu
    res["server_wall_s"] = s.wall
    res["server_peak_rss_kib"] = s.peak_rss
    res["server_idle_rss_kib"] = idle_rss
    res["load"] = (s.load0, s.load1)
    res["late_ms"] = (s.late_ms(0.5), s.late_ms(0.99), s.late_ms(1.0))
    res["sched"] = s.waits()
    res["meets"] = (res["sessions_failed"] == 0 and res["connect_failed"] == 0 and res["unfinished"] == 0 and
                    res["ratio_median"] >= 0.95 and res["ratio_p10"] >= 0.9)
    return res


def print_step(res, args):
    cores = res["server_cpu_s"] / res["server_wall_s"] if res["server_wall_s"] > 0 else 0
    print(f"sessions                {res['clients']} concurrent (peak {res['peak_connected']} connected), "
          f"cap {float(res['cap_bps']) / 1e6:g} Mbit/s x {1 - res['spread']:.2f}..{1 + res['spread']:.2f}, "
          f"{args.seconds:g} s")
    print(f"sessions completed      {res['sessions_completed']}")
    print(f"sessions failed         {res['sessions_failed']} (+ {res['connect_failed']} connects failed, "
          f"{res['unfinished']} unfinished at the hard stop)")
    for msg, n in res["errors"].items():
        print(f"  {n:6d} x {msg}")
    print(f"aggregate throughput    {res['payload_mbps']:.1f} Mbit/s payload")
    print(f"achieved/cap            min {res['ratio_min']:.3f}  p10 {res['ratio_p10']:.3f}  median "
          f"{res['ratio_median']:.3f}  p90 {res['ratio_p90']:.3f}  max {res['ratio_max']:.3f}")
    print(f"server                  CPU {res['server_cpu_s']:.1f} s over {res['server_wall_s']:.1f} s "
          f"({100 * cores:.0f} % of one core, {args.threads} io threads), RSS peak "
          f"{res['server_peak_rss_kib'] / 1024:.0f} MiB (idle {res['server_idle_rss_kib'] / 1024:.0f} MiB)")
    print(f"generator               CPU {res['generator_cpu_s']:.1f} s ({100 * res['generator_cpu_s'] / res['seconds']:.0f}"
          f" % of one core, {res['threads']} thread(s)), "
          f"RSS peak {res['generator_peak_rss_kib'] / 1024:.0f} MiB")
    print(f"machine                 load average {res['load'][0]:.1f} at the start, {res['load'][1]:.1f} at the end "
          f"({os.cpu_count()} cores); a 20 ms sleep woke late by median {res['late_ms'][0]:.1f} ms, "
          f"p99 {res['late_ms'][1]:.1f} ms, max {res['late_ms'][2]:.0f} ms")
    for who, (run, wait) in res["sched"].items():
        print(f"  {who + ' threads':<21} ran {run:.1f} s on a CPU and waited {wait:.1f} s runnable for one "
              f"({100 * wait / max(1e-9, run + wait):.0f} % of their runnable time queued behind other processes)")
    print(f"targets                 median >= 0.95, p10 >= 0.9, no failures: {'met' if res['meets'] else 'MISSED'}")


def print_limits(res, args, hard_fds):
    n = res["clients"]
    per_session_kib = max(1.0, (res["server_peak_rss_kib"] - res["server_idle_rss_kib"]) / max(1, n))
    cores = res["server_cpu_s"] / res["server_wall_s"] if res["server_wall_s"] > 0 else 0
    cpu_per_session = cores / max(1, n)
    # The server can have the machine's cores less what the generator needs beside it.
    generator_cores = res["generator_cpu_s"] / res["seconds"] if res["seconds"] > 0 else 0
    server_cores = max(0.1, min(args.threads, (os.cpu_count() or 1) - generator_cores))
    by_fd = hard_fds - FD_RESERVE
    by_mem = int(mem_available_kib() / per_session_kib)
    by_cpu = int(server_cores / cpu_per_session) if cpu_per_session > 0 else 0
    limits = sorted([(by_fd, "file descriptors"), (by_mem, "memory"), (by_cpu, "CPU")])
    print(f"limits on this machine  fds: {by_fd} sessions (ulimit -n hard {hard_fds}, one descriptor per session "
          f"each side); memory: ~{by_mem} ({per_session_kib:.0f} KiB server RSS per session, "
          f"{mem_available_kib() / 1048576:.1f} GiB available); CPU: ~{by_cpu} ({100 * cpu_per_session * 1000:.2f} % "
          f"of a core per 1000 sessions, {server_cores:.1f} cores left beside the generator; extrapolated from "
          f"this step, as if the machine were not shared)")
    print(f"first limit             {limits[0][1]}, at about {limits[0][0]} sessions")
    run, wait = res["sched"].get("server", (0.0, 0.0))
    if not res["meets"] and run + wait > 0 and wait / (run + wait) >= 0.5:
        print(f"why this step missed    CPU: the server's threads waited for a CPU {100 * wait / (run + wait):.0f} % of "
              f"the time they were runnable (load average {res['load'][1]:.1f} on {os.cpu_count()} cores): the "
              f"machine's other processes, not descriptors or memory")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--build", default=os.path.join(netlab.REPO, "build"))
    ap.add_argument("--clients", type=int, default=200)
    ap.add_argument("--seconds", type=float, default=15)
    ap.add_argument("--bandwidth", default="1M")
    ap.add_argument("--spread", type=float, default=0.5)
    ap.add_argument("--threads", type=int, default=2, help="server io threads")
    ap.add_argument("--generator-threads", type=int, default=1)
    ap.add_argument("--sources", type=int, default=0, help="loopback source addresses for the sessions")
    ap.add_argument("--grace", type=float, default=60, help="seconds running sessions may take after the end")
    ap.add_argument("--ladder", default="", help="session counts to step through, e.g. 2500,5000,10000,15000")
    ap.add_argument("--name", default="sample")
    ap.add_argument("inputs", nargs="*")
    args = ap.parse_args()
    try:
        counts = [int(v) for v in args.ladder.split(",")] if args.ladder else [args.clients]
        if any(c < 1 or c > 100000 for c in counts) or not 0.5 <= args.seconds <= 600:
            raise ValueError("sessions 1..100000, seconds 0.5..600")
        if netlab.parse_rate(args.bandwidth) <= 0:
            raise ValueError("--bandwidth must be a positive rate: the targets are relative to the cap")
    except ValueError as e:
        print(f"load_bench: bad value: {e}", file=sys.stderr)
        sys.exit(1)
    build = os.path.abspath(args.build)
    server_bin = netlab.program(build, "server/mocast-server")
    bench_bin = netlab.program(build, "server/mocast-load-bench")
    need = max(counts) + FD_RESERVE
    soft, hard = fd_limit_for(need)
    print(f"ulimit -n               {soft} (hard {hard}) for the server and the generator, set by this script")
    inputs = args.inputs or [sample_file(build, server_bin)]
    log_path = os.path.join(build, "load_bench_server.log")
    with open(log_path, "w") as log:
        server, endpoint = netlab.start_server(
            # Every session of the generator may come from one loopback address, at any cap:
            # the per-address limit and the reserved slots (defences against one hostile
            # client) are lifted for this capacity measurement.
            [server_bin, "--port", "0", "--threads", str(args.threads), "--quiet", "--max-sessions",
             str(max(counts) + 16), "--max-per-address", "0", "--reserved-sessions", "0"] + inputs, 600, stderr=log)
    try:
        port = endpoint.rsplit(":", 1)[1]
        time.sleep(0.5)
        idle_rss = status_kib(server.pid, "VmRSS")
        first_miss = None
        last = None
        for i, n in enumerate(counts):
            if i:
                print()
                time.sleep(2)  # closed sessions leave TIME_WAIT and the server's map
            res = run_step(args, bench_bin, port, n, server.pid, idle_rss)
            print_step(res, args)
            last = res
            if not res["meets"] and first_miss is None:
                first_miss = res
                if len(counts) > 1:
                    break
        print()
        print_limits(last, args, hard)
        if len(counts) > 1:
            if first_miss:
                why = ("failures: " + ", ".join(first_miss["errors"])) if first_miss["errors"] else \
                      f"achieved/cap median {first_miss['ratio_median']:.3f}, p10 {first_miss['ratio_p10']:.3f}"
                print(f"ladder                  first count that misses the targets: {first_miss['clients']} ({why})")
            else:
                print(f"ladder                  every count met the targets, up to {counts[-1]}")
    finally:
        netlab.stop(server)
    sys.exit(0 if (first_miss is None) else 2)


if __name__ == "__main__":
    main()
