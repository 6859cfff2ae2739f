#!/usr/bin/python3
"""Many viewers on one shaped link: 1, 4 and 16 mocast-fetch clients share one tbf-shaped
10 Mbit/s link (scripts/netlab.py: two network namespaces, a veth pair, tbf on the
server -> client direction with a tail-drop queue, the RTT from the delay relay).

For each viewer count, once without per-session caps (TCP alone shares the link) and once with
each session capped by the server at --cap-fraction of its fair share (link rate / viewers),
all clients start together and fetch the whole sequence, twice:
  - the link: N sessions of mocast-load-bench (--per-session), which read the stream without
    decoding it, so what they measure is the link's share and not how fast N decoders get the
    machine's cores: per session the time until the base packet is in and until the first
    payload with KG <= --kg is in, its throughput (payload bytes over its time to the end),
    Jain's fairness index of those throughputs ((sum x)^2 / (n sum x^2): 1 = equal shares),
    their sum and the bottleneck's drops;
  - the viewers: N mocast-fetch, which decode and reconstruct after every payload as a viewer
    does: the time to the first frame (base packet in, decoded and reconstructed) and to KG
    1 % on screen. On one machine these N decoders share its cores (the figures say how long
    N viewers on this machine wait, which on separate machines would be the link figures plus
    one decode each), and a client busy decoding reads its socket later, so its throughput is
    printed too.
Min / median / max over the clients. Writes every client's figures to
<build>/experiments/shared_link.csv and each viewer's arrival log to
<build>/experiments/shared-<viewers>-<caps>-<client>.csv.

Needs root (exits 2 with the reason otherwise). Every wait is bounded; the link is torn down on
Ctrl-C and errors.

Usage: /usr/bin/python3 scripts/shared_link.py [--build DIR] [--rate 10M] [--viewers 1,4,16]
       [--rtt 40ms] [--queue 100ms] [--sequence pcow] [--cap-fraction 0.9] [--kg 1.0]
"""
import argparse
import csv
import json
import os
import statistics
import subprocess
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import netlab  # noqa: E402


def summary(values, digits=0):
    vals = [v for v in values if v is not None]
    if not vals:
        return "-"
    missing = len(values) - len(vals)
    text = "/".join(f"{v:.{digits}f}" for v in (min(vals), statistics.median(vals), max(vals)))
    return text + (f" ({missing} never)" if missing else "")


def cap_text(cap, args):
    return f"{netlab.rate_label(cap)} ({args.cap_fraction:g} x share)" if cap else "none"


def run_viewers(link, fetch_bin, endpoint, name, n, cap_bps, kg, out_dir, tag, timeout_s):
    procs, logs = [], []
    for i in range(n):
        log = os.path.join(out_dir, f"shared-{tag}-{i}.csv")
        if os.path.exists(log):
            os.remove(log)  # this script's own log of an earlier run: mocast-fetch never overwrites one
        cmd = [fetch_bin, endpoint, name, "--log", log, "--quiet"]
        if cap_bps:
            cmd += ["--bandwidth", str(int(cap_bps))]
        logs.append(log)
        procs.append(link.popen_client(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True))
    deadline = time.time() + timeout_s
    for p in procs:
        try:
            p.wait(timeout=max(1, deadline - time.time()))
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()
    clients = []
    for i, (p, log) in enumerate(zip(procs, logs)):
        if p.returncode != 0:
            print(f"viewer {i} failed ({p.returncode}): {p.stderr.read().strip()}", file=sys.stderr)
            sys.exit(2)
        rows = netlab.read_arrivals(log)
        last = rows[-1]
        hit = next((r for r in rows if r["kg_reported"] <= kg), None)
        clients.append({
            "client": i,
            "first_frame_ms": rows[0]["decoded_ms"],
            "kg_ms": hit["decoded_ms"] if hit else None,
            "mbps": last["bytes"] * 8 / (last["arrival_ms"] / 1000) / 1e6 if last["arrival_ms"] > 0 else None,
            "bytes": int(last["bytes"]),
            "last_ms": last["arrival_ms"],
        })
    return clients


def run_link_sessions(link, bench_bin, endpoint, name, n, cap_bps, kg, timeout_s):
    """n non-decoding sessions at once (mocast-load-bench --per-session): per session Mbit/s, ms to
    the base packet and to the KG mark."""
    host, port = endpoint.rsplit(":", 1)
    cmd = [bench_bin, "--host", host, "--port", port, "--name", name, "--clients", str(n), "--once",
           "--bandwidth", str(int(cap_bps)), "--spread", "0", "--grace", str(int(timeout_s)), "--per-session",
           str(kg), "--json"]
    r = subprocess.run(link.client_cmd(cmd), capture_output=True, text=True, timeout=timeout_s + 60)
    if not r.stdout.strip():
        print(f"mocast-load-bench failed ({r.returncode}): {r.stderr.strip()}", file=sys.stderr)
        sys.exit(2)
    res = json.loads(r.stdout)
    if res["sessions_completed"] != n or res["sessions_failed"] or res["connect_failed"]:
        print(f"link sessions: {res['sessions_completed']} of {n} completed, {res['sessions_failed']} failed, "
              f"errors {res['errors']}", file=sys.stderr)
        sys.exit(2)
    return [{"client": i, "base_ms": rec["base_ms"], "kg_ms": rec["kg_ms"] if rec["kg_ms"] >= 0 else None,
             "mbps": rec["mbps"]} for i, rec in enumerate(res["sessions"])]


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--build", default=os.path.join(netlab.REPO, "build"))
    ap.add_argument("--rate", default="10M")
    ap.add_argument("--viewers", default="1,4,16")
    ap.add_argument("--rtt", default="40ms")
    ap.add_argument("--queue", default="100ms")
    ap.add_argument("--sequence", default="pcow")
    ap.add_argument("--cap-fraction", type=float, default=0.9)
    ap.add_argument("--kg", type=float, default=1.0, help="quality whose arrival is timed (percent)")
    ap.add_argument("--timeout", type=float, default=300, help="seconds one configuration may take")
    args = ap.parse_args()
    try:
        rate = netlab.parse_rate(args.rate)
        rtt = netlab.parse_ms(args.rtt)
        queue = netlab.parse_ms(args.queue)
        counts = [int(v) for v in args.viewers.split(",")]
        if rate <= 0 or any(c < 1 or c > 64 for c in counts) or not 0 < args.cap_fraction <= 2:
            raise ValueError("rate > 0, viewers 1..64, cap fraction in (0, 2]")
    except ValueError as e:
        print(f"shared_link: bad value: {e}", file=sys.stderr)
        sys.exit(1)
    reason = netlab.unavailable_reason()
    if reason:
        print(f"shared_link: unavailable: {reason}", file=sys.stderr)
        sys.exit(2)
    netlab.install_signal_teardown()
    build = os.path.abspath(args.build)
    server_bin, fetch_bin = netlab.binaries(build)
    bench_bin = netlab.program(build, "server/mocast-load-bench")
    (path,) = netlab.encoded_files(build, server_bin, [args.sequence])
    out_dir = os.path.join(build, "experiments")
    results = []
    try:
        with netlab.ShapedLink(rate, rtt_ms=rtt, queue_ms=queue) as link:
            _, endpoint = link.start_server(server_bin, ["--quiet", "--max-sessions", "256", path])
            print(f"link: {link.describe()}; sequence {args.sequence} ({os.path.getsize(path)} bytes)")
            for n in counts:
                for capped in (False, True):
                    cap = rate / n * args.cap_fraction if capped else 0
                    tag = f"{n}-{'cap' if capped else 'nocap'}"
                    before = link.shaper_stats()
                    sessions = run_link_sessions(link, bench_bin, endpoint, args.sequence, n, cap, args.kg,
                                                 args.timeout)
                    after = link.shaper_stats()
                    link_drops = after["drops"] - before["drops"]
                    clients = run_viewers(link, fetch_bin, endpoint, args.sequence, n, cap, args.kg, out_dir, tag,
                                          args.timeout)
                    before = after
                    after = link.shaper_stats()
                    results.append((n, cap, sessions, link_drops, clients, after["drops"] - before["drops"]))
                    print(f"  {n} viewers, {'cap ' + netlab.rate_label(cap) if cap else 'no cap'}: done",
                          file=sys.stderr)
    except KeyboardInterrupt:
        print("shared_link: interrupted; the link is torn down", file=sys.stderr)
        sys.exit(130)

    size_mbit = os.path.getsize(path) * 8 / 1e6
    print()
    print(f"The link: {args.rate}bit/s tbf, RTT {rtt:g} ms, queue {args.queue}; N sessions reading {args.sequence} "
          f"without decoding; min/median/max over the sessions")
    print(f"{'viewers':>7}  {'cap per session':<24}{'base in ms':>20}{'KG ' + str(args.kg) + ' % in ms':>22}"
          f"{'Mbit/s per session':>22}{'Jain':>7}{'sum Mbit/s':>11}{'drops':>7}")
    for n, cap, sessions, drops, _, _ in results:
        mbps = [c["mbps"] for c in sessions]
        # All sessions start together: the sum is all payload over the longest session.
        longest = max(size_mbit / m for m in mbps if m > 0)
        print(f"{n:>7}  {cap_text(cap, args):<24}{summary([c['base_ms'] for c in sessions]):>20}"
              f"{summary([c['kg_ms'] for c in sessions]):>22}{summary(mbps, 2):>22}"
              f"{netlab.jain_index(mbps):>7.3f}{n * size_mbit / longest:>11.2f}{drops:>7}")
    print()
    print(f"The viewers: N mocast-fetch on the same link, each decoding and reconstructing after every payload "
          f"(the N decoders share this machine's {os.cpu_count()} cores; load average {os.getloadavg()[0]:.1f})")
    print(f"{'viewers':>7}  {'cap per session':<24}{'first frame ms':>20}{'KG ' + str(args.kg) + ' % ms':>22}"
          f"{'Mbit/s per viewer':>22}{'Jain':>7}{'sum Mbit/s':>11}{'drops':>7}")
    csv_path = os.path.join(out_dir, "shared_link.csv")
    with open(csv_path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["viewers", "cap_bps", "kind", "client", "first_frame_ms", "base_in_ms", "kg_ms", "mbps", "bytes",
                    "last_ms"])
        for n, cap, sessions, _, clients, drops in results:
            for c in sessions:
                w.writerow([n, int(cap), "link", c["client"], "", c["base_ms"], c["kg_ms"], c["mbps"], "", ""])
            for c in clients:
                w.writerow([n, int(cap), "viewer", c["client"], c["first_frame_ms"], "", c["kg_ms"], c["mbps"],
                            c["bytes"], c["last_ms"]])
            mbps = [c["mbps"] for c in clients]
            jain = netlab.jain_index(mbps)
            total = sum(c["bytes"] for c in clients) * 8 / (max(c["last_ms"] for c in clients) / 1000) / 1e6
            print(f"{n:>7}  {cap_text(cap, args):<24}{summary([c['first_frame_ms'] for c in clients]):>20}"
                  f"{summary([c['kg_ms'] for c in clients]):>22}{summary(mbps, 2):>22}"
                  f"{jain:>7.3f}{total:>11.2f}{drops:>7}")
    print("(base in: the base packet's last byte read; first frame: base packet in, decoded and reconstructed;")
    print(" link sessions are timed from their Subscribe on an open connection, viewers from mocast-fetch's start")
    print(" (connect, Hello/Welcome and Subscribe: 3 round trips more); Mbit/s: payload bytes over that time to the")
    print(" last payload;")
    print(" sum: all payload over the longest time)")
    print(f"wrote {csv_path}")


if __name__ == "__main__":
    main()
