#!/usr/bin/python3
"""Many viewers on one shaped link: 1, 4 and 16 mocast-fetch clients share one tbf-shaped
10 Mbit/s link (scripts/netlab.py: two network namespaces, a veth pair, tbf on the
server -> client direction with a tail-drop queue, the RTT from the delay relay).

For each viewer count, once without per-session caps (TCP alone shares the link) and once with
each session capped by the server at --cap-fraction of its fair share (link rate / viewers),
all clients start together and fetch the whole sequence. Prints per configuration the time to
the first frame (base packet in, decoded and reconstructed) and to KG 1 % (the first payload
whose reported KG error is at most 1 %), min / median / max over the clients, each client's
throughput (payload bytes over its own time to the last payload), Jain's fairness index of
those throughputs ((sum x)^2 / (n sum x^2): 1 = equal shares), and the bottleneck's drops.
Writes every client's figures to <build>/experiments/shared_link.csv and each client's arrival
log to <build>/experiments/shared-<viewers>-<caps>-<client>.csv.

Needs root (exits 2 with the reason otherwise). Every wait is bounded; the link is torn down on
Ctrl-C and errors.

Usage: /usr/bin/python3 scripts/shared_link.py [--build DIR] [--rate 10M] [--viewers 1,4,16]
       [--rtt 40ms] [--queue 100ms] [--sequence pcow] [--cap-fraction 0.9] [--kg 1.0]
"""
import argparse
import csv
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


def run_viewers(link, fetch_bin, endpoint, name, n, cap_bps, kg, out_dir, tag, timeout_s):
    procs, logs = [], []
    for i in range(n):
        log = os.path.join(out_dir, f"shared-{tag}-{i}.csv")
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
                    clients = run_viewers(link, fetch_bin, endpoint, args.sequence, n, cap, args.kg, out_dir, tag,
                                          args.timeout)
                    after = link.shaper_stats()
                    results.append((n, cap, clients, after["drops"] - before["drops"]))
                    print(f"  {n} viewers, {'cap ' + netlab.rate_label(cap) if cap else 'no cap'}: done",
                          file=sys.stderr)
    except KeyboardInterrupt:
        print("shared_link: interrupted; the link is torn down", file=sys.stderr)
        sys.exit(130)

    print()
    print(f"{len(counts)} viewer counts on one {args.rate}bit/s tbf link, RTT {rtt:g} ms, queue {args.queue}: "
          f"min/median/max over the viewers")
    print(f"{'viewers':>7}  {'cap per session':<16}{'first frame ms':>20}{'KG ' + str(args.kg) + ' % ms':>22}"
          f"{'Mbit/s per viewer':>22}{'Jain':>7}{'sum Mbit/s':>11}{'drops':>7}")
    csv_path = os.path.join(out_dir, "shared_link.csv")
    with open(csv_path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["viewers", "cap_bps", "client", "first_frame_ms", "kg_ms", "mbps", "bytes", "last_ms"])
        for n, cap, clients, drops in results:
            for c in clients:
                w.writerow([n, int(cap), c["client"], c["first_frame_ms"], c["kg_ms"], c["mbps"], c["bytes"],
                            c["last_ms"]])
            mbps = [c["mbps"] for c in clients]
            jain = netlab.jain_index(mbps)
            total = sum(c["bytes"] for c in clients) * 8 / (max(c["last_ms"] for c in clients) / 1000) / 1e6
            cap_text = f"{netlab.rate_label(cap)} ({args.cap_fraction:g} x share)" if cap else "none"
            print(f"{n:>7}  {cap_text:<16}{summary([c['first_frame_ms'] for c in clients]):>20}"
                  f"{summary([c['kg_ms'] for c in clients]):>22}{summary(mbps, 2):>22}"
                  f"{jain:>7.3f}{total:>11.2f}{drops:>7}")
    print("(first frame: base packet in, decoded and reconstructed; times from each viewer's Subscribe; Mbit/s:")
    print(" payload bytes over the viewer's time to its last payload; sum: all payload over the longest time)")
    print(f"wrote {csv_path}")


if __name__ == "__main__":
    main()
