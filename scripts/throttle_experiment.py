#!/usr/bin/python3
"""Throttled-transmission experiment in the form of the paper's Table 5.

For each shared sequence (cow, dance, chicken) and each rate (4.49 Mbit/s, the paper's, and a
second one), prints the time until the base packet is in, decoded and reconstructed, then the
added time for +20 %, +40 %, +60 % of the coefficients (the chunk whose recorded significant
fraction first reaches base + 20 %, ...), beside the paper's Table 5a.

--link app   loopback; the server's per-session token bucket throttles (how fast the server
             paces itself). Works everywhere.
--link tbf   a real shaped link (scripts/netlab.py): server and client in two network
             namespaces joined by a veth pair, tc tbf shaping server -> client at the rate with a
             tail-drop queue (--queue, default 100 ms), each --rtt (default 0 and 40 ms, added by a
             userspace delay relay since this kernel has no netem). TCP's slow start, the queue
             and the RTT now appear. The app-level rows are measured in the same run and printed
             beside the shaped ones (--no-app skips them). Needs root: without it (or without
             netns support) it says so and exits 2.

Writes to <build>/experiments/: arrivals_<link>.csv (every payload's arrival in every run) and
kg_over_time_<sequence>_<link>.png (reported KG error over time, one curve per rate and RTT;
the tbf plots show the app-level curves dashed). The OBJ archives are unpacked into
<build>/test-data/, never into the repository; encoded files are cached in
<build>/experiments/encoded/. Every wait is bounded; shaped links are torn down also on Ctrl-C.

Usage: /usr/bin/python3 scripts/throttle_experiment.py [--link app|tbf] [--build DIR] [--runs N]
       [--bandwidth 4.49M] [--second-bandwidth 1M] [--rtt 0,40ms] [--queue 100ms] [--no-app]
       [--sequences pcow,pdance,chickenCrossing]
(matplotlib comes from the system python: /usr/bin/python3.)
"""
import argparse
import csv
import os
import statistics
import subprocess
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import netlab  # noqa: E402

# The paper's Table 5a (4.49 Mbit/s): base packet, +20 %, +40 %, +60 % in milliseconds.
PAPER = {
    "pcow": ("Cow", (320, 67, 115, 138)),
    "pdance": ("Dance", (451, 84, 135, 171)),
    "chickenCrossing": ("Chicken", (347, 65, 108, 129)),
}
CSV_FIELDS = ["link", "rate_bps", "rtt_ms", "sequence", "run", "chunk", "arrival_ms", "decoded_ms", "bytes",
              "kg_reported", "significant_fraction", "connection"]


def fetch(cmd_prefix, fetch_bin, endpoint, name, bandwidth, log_path):
    if os.path.exists(log_path):
        os.remove(log_path)  # this script's own log of an earlier run: mocast-fetch never overwrites one
    cmd = cmd_prefix + [fetch_bin, endpoint, name, "--log", log_path, "--quiet"]
    if bandwidth:
        cmd += ["--bandwidth", bandwidth]
    r = subprocess.run(cmd, timeout=600, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    if r.returncode != 0:
        print(f"mocast-fetch failed ({r.returncode}): {r.stderr.strip()}", file=sys.stderr)
        sys.exit(2)
    return netlab.read_arrivals(log_path)


def table_times(rows):
    """[base in, base decoded, +20 %, +40 %, +60 % added] in ms (None where not reached), and the
    goodput in Mbit/s (payload bytes over the time to the last payload)."""
    base = rows[0]
    out = [base["arrival_ms"], base["decoded_ms"]]
    for extra in (0.2, 0.4, 0.6):
        hit = next((r for r in rows if r["significant_fraction"] >= base["significant_fraction"] + extra - 1e-4), None)
        out.append(hit["decoded_ms"] - base["decoded_ms"] if hit else None)
    last = rows[-1]
    out.append(last["bytes"] * 8 / (last["arrival_ms"] / 1000) / 1e6 if last["arrival_ms"] > 0 else None)
    return out


def medians(runs):
    cols = []
    for col in range(len(runs[0])):
        vals = [r[col] for r in runs if r[col] is not None]
        cols.append(statistics.median(vals) if vals else None)
    return cols


def fmt(v, width=7, digits=0):
    return f"{'-':>{width}}" if v is None else f"{v:{width}.{digits}f}"


class Experiment:
    def __init__(self, args):
        self.args = args
        self.build = os.path.abspath(args.build)
        self.server_bin, self.fetch_bin = netlab.binaries(self.build)
        self.names = args.sequences.split(",")
        self.files = netlab.encoded_files(self.build, self.server_bin, self.names)
        self.out = os.path.join(self.build, "experiments")
        self.rates = [args.bandwidth, args.second_bandwidth]
        self.results = {}  # (link label, rate text) -> {name: (medians, bytes)}
        self.curves = {}   # name -> [(link label, rate text, rows of run 0)]
        self.csv_rows = {}  # link -> rows

    def measure(self, link, label, rate, rtt_ms, cmd_prefix, endpoint, cap):
        results = {}
        for name in self.names:
            runs = []
            first_rows = None
            for run in range(self.args.runs):
                log = os.path.join(self.out, f"{name}-{label.replace(' ', '')}-{rate}-{run}.csv")
                rows = fetch(cmd_prefix, self.fetch_bin, endpoint, name, cap, log)
                runs.append(table_times(rows))
                first_rows = first_rows or rows
                for r in rows:
                    self.csv_rows.setdefault(link, []).append(
                        [link, int(netlab.parse_rate(rate)), rtt_ms, name, run, int(r["chunk"]), r["arrival_ms"],
                         r["decoded_ms"], int(r["bytes"]), r["kg_reported"], r["significant_fraction"],
                         int(r["connection"])])
            results[name] = (medians(runs), int(first_rows[-1]["bytes"]))
            self.curves.setdefault(name, []).append((label, rate, first_rows))
        self.results[(label, rate)] = results

    def run_app(self):
        proc, endpoint = netlab.start_server([self.server_bin, "--port", "0", "--quiet"] + self.files, 600)
        try:
            for rate in self.rates:
                self.measure("app", "app", rate, 0.0, [], endpoint, rate)
        finally:
            netlab.stop(proc)

    def run_tbf(self):
        for rate in self.rates:
            for rtt in self.args.rtts:
                label = f"tbf RTT {rtt:g}"
                with netlab.ShapedLink(netlab.parse_rate(rate), rtt_ms=rtt, queue_ms=self.args.queue_ms) as link:
                    print(f"link: {link.describe()}", file=sys.stderr)
                    _, endpoint = link.start_server(self.server_bin, ["--quiet"] + self.files)
                    before = link.shaper_stats()
                    self.measure("tbf", label, rate, rtt, link.client_cmd([]), endpoint, None)
                    after = link.shaper_stats()
                    print(f"  bottleneck: {after['bytes'] - before['bytes']} bytes in {after['packets'] - before['packets']}"
                          f" packets, {after['drops'] - before['drops']} dropped", file=sys.stderr)

    def print_tables(self):
        labels = [lab for lab in dict.fromkeys(k[0] for k in self.results)]
        for rate in self.rates:
            print()
            print(f"Table 5 form at {rate}bit/s (median of {self.args.runs} runs; ms)")
            print(f"{'sequence':<16}{'link':<14}{'in':>7}{'base':>7}{'+20%':>7}{'+40%':>7}{'+60%':>7}"
                  f"{'Mbit/s':>8}{'bytes':>9}")
            for name in self.names:
                for label in labels:
                    res = self.results.get((label, rate), {}).get(name)
                    if not res:
                        continue
                    t, nbytes = res
                    print(f"{name:<16}{label:<14}" + "".join(fmt(v) for v in t[:5]) + fmt(t[5], 8, 2) +
                          f"{nbytes:>9}")
                if name in PAPER and netlab.parse_rate(rate) == 4.49e6:
                    print(f"{name:<16}{'paper':<14}{'':>7}" + "".join(f"{v:>7}" for v in PAPER[name][1]))
        print("(in = the base packet's last byte arrived; base = it is in, decoded and reconstructed (GFT bases")
        print(" rebuilt); +x% = added time until x % more of the coefficients are in and decoded; Mbit/s = payload")
        print(" bytes over the time to the last one; times from mocast-fetch's start on a fresh connection: TCP's")
        print(" handshake, Hello/Welcome and Subscribe, 3 round trips, come before the first byte of the base)")

    def write_csv(self):
        for link, rows in self.csv_rows.items():
            path = os.path.join(self.out, f"arrivals_{link}.csv")
            with open(path, "w", newline="") as f:
                w = csv.writer(f)
                w.writerow(CSV_FIELDS)
                w.writerows(rows)
            print(f"wrote {path}")

    def plot(self, links):
        try:
            import matplotlib
            matplotlib.use("Agg")
            import matplotlib.pyplot as plt
        except ImportError:
            print("matplotlib missing: run with /usr/bin/python3 for the plots", file=sys.stderr)
            return
        for name, curves in self.curves.items():
            for link in links:
                fig, ax = plt.subplots(figsize=(7, 4.2))
                for label, rate, rows in curves:
                    if not label.startswith(link) and not (link == "tbf" and label == "app"):
                        continue
                    dashed = link == "tbf" and label == "app"
                    t = [r["decoded_ms"] for r in rows]
                    kg = [r["kg_reported"] for r in rows]
                    ax.step(t, kg, where="post", marker="o", markersize=3, linestyle="--" if dashed else "-",
                            label=f"{label}, {rate}bit/s")
                ax.set_yscale("log")
                ax.set_xlabel("time since mocast-fetch started (ms; connect, handshake and Subscribe included)")
                ax.set_ylabel("KG error after the chunk (%)")
                title = "app-level throttle (loopback)" if link == "app" else "tbf-shaped link (app-level dashed)"
                ax.set_title(f"{name}: {title}")
                ax.grid(True, which="both", alpha=0.3)
                ax.legend(fontsize=8)
                path = os.path.join(self.out, f"kg_over_time_{name}_{link}.png")
                fig.tight_layout()
                fig.savefig(path, dpi=120)
                plt.close(fig)
                print(f"wrote {path}")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--link", choices=["app", "tbf"], default="app")
    ap.add_argument("--build", default=os.path.join(netlab.REPO, "build"))
    ap.add_argument("--sequences", default="pcow,pdance,chickenCrossing")
    ap.add_argument("--bandwidth", default="4.49M")
    ap.add_argument("--second-bandwidth", default="1M")
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--rtt", default="0,40ms", help="round-trip times of the shaped link, comma-separated")
    ap.add_argument("--queue", default="100ms", help="bottleneck queue, as time at the link rate")
    ap.add_argument("--no-app", action="store_true", help="with --link tbf: skip the app-level rows")
    args = ap.parse_args()
    try:
        args.rtts = [netlab.parse_ms(x) for x in args.rtt.split(",")]
        args.queue_ms = netlab.parse_ms(args.queue)
        for r in (args.bandwidth, args.second_bandwidth):
            if netlab.parse_rate(r) <= 0:
                raise ValueError(r)
    except ValueError as e:
        print(f"throttle_experiment: bad value: {e}", file=sys.stderr)
        sys.exit(1)
    if args.runs < 1 or args.runs > 50:
        print("throttle_experiment: --runs must be 1..50", file=sys.stderr)
        sys.exit(1)
    if args.link == "tbf":
        reason = netlab.unavailable_reason()
        if reason:
            print(f"throttle_experiment: --link tbf unavailable: {reason}", file=sys.stderr)
            sys.exit(2)
        netlab.install_signal_teardown()
    exp = Experiment(args)
    try:
        if args.link == "app" or not args.no_app:
            exp.run_app()
        if args.link == "tbf":
            exp.run_tbf()
    except KeyboardInterrupt:
        print("throttle_experiment: interrupted; servers stopped, shaped links torn down", file=sys.stderr)
        sys.exit(130)
    exp.print_tables()
    exp.write_csv()
    exp.plot(["app"] if args.link == "app" else ["tbf"])


if __name__ == "__main__":
    main()
