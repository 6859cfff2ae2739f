#!/usr/bin/python3
"""Throttled-transmission experiment in the form of the paper's Table 5.

Runs mocast-server and mocast-fetch on loopback with a per-session bandwidth cap (4.49 Mbit/s,
the paper's, and a second rate), for each shared sequence, and prints:
  - the time until the base packet is in and decoded,
  - the added time for +20 %, +40 %, +60 % of the coefficients (the chunk whose recorded
    significant fraction first reaches base + 20 %, ...), measured to "in and decoded",
beside the paper's Table 5a, then writes one PNG per sequence of the reported KG error over time.

The OBJ archives are unpacked into <build>/test-data/ (as the test fixture does), never into
the repository. Encoded files are cached in <build>/experiments/encoded/ (redone when the
server binary is newer). Loopback only;
every wait is bounded.

Usage: /usr/bin/python3 scripts/throttle_experiment.py [--build DIR] [--runs N]
       [--bandwidth 4.49M] [--second-bandwidth 1M] [--sequences pcow,pdance,chickenCrossing]
(matplotlib comes from the system python: /usr/bin/python3.)
"""
import argparse
import csv
import os
import signal
import statistics
import subprocess
import sys
import tarfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(HERE)
DATA = os.path.normpath(os.path.join(REPO, "..", "shared", "data", "obj-sequences"))

# The paper's Table 5a (4.49 Mbit/s): base packet, +20 %, +40 %, +60 % in milliseconds.
PAPER = {
    "pcow": ("Cow", (320, 67, 115, 138)),
    "pdance": ("Dance", (451, 84, 135, 171)),
    "chickenCrossing": ("Chicken", (347, 65, 108, 129)),
}


def parse_rate(text):
    scale = {"k": 1e3, "K": 1e3, "M": 1e6, "m": 1e6, "G": 1e9, "g": 1e9}
    if text[-1] in scale:
        return float(text[:-1]) * scale[text[-1]]
    return float(text)


def unpack(build, name):
    """The OBJ folder of `name` under <build>/test-data, unpacked once."""
    out = os.path.join(build, "test-data")
    folder = os.path.join(out, name)
    stamp = os.path.join(out, name + ".unpacked")
    if not os.path.exists(stamp):
        archive = os.path.join(DATA, name + ".tar.xz")
        print(f"unpacking {archive} into {out}", file=sys.stderr)
        os.makedirs(out, exist_ok=True)
        with tarfile.open(archive, "r:xz") as tar:
            tar.extractall(out)
        open(stamp, "w").close()
    return folder


def start_server(server_bin, args, timeout_s):
    """Starts mocast-server with --port 0; returns (process, "host:port") once it listens."""
    proc = subprocess.Popen([server_bin, "--port", "0", "--quiet"] + args, stdout=subprocess.PIPE,
                            stderr=sys.stderr, text=True)
    deadline = time.time() + timeout_s
    line = ""
    while time.time() < deadline:
        line = proc.stdout.readline()
        if line.startswith("listening on "):
            return proc, line.split()[-1]
        if proc.poll() is not None:
            break
    proc.kill()
    raise SystemExit(f"mocast-server did not start: {line!r}")


def stop_server(proc):
    proc.send_signal(signal.SIGTERM)
    try:
        proc.wait(timeout=10)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()


def encoded_files(build, server_bin, names):
    """Encodes the sequences once (by the server itself, --save) and returns their paths."""
    enc = os.path.join(build, "experiments", "encoded")
    os.makedirs(enc, exist_ok=True)
    # A file older than the server binary may be of an older format (or encoder): redo it.
    def stale(n):
        path = os.path.join(enc, n + ".mocast")
        return not os.path.exists(path) or os.path.getmtime(path) < os.path.getmtime(server_bin)
    missing = [n for n in names if stale(n)]
    for n in missing:
        if os.path.exists(os.path.join(enc, n + ".mocast")):
            os.remove(os.path.join(enc, n + ".mocast"))
    if missing:
        print(f"encoding {', '.join(missing)} (once; cached in {enc})", file=sys.stderr)
        proc, _ = start_server(server_bin, ["--save", enc] + [unpack(build, n) for n in missing], 3600)
        stop_server(proc)
    return [os.path.join(enc, n + ".mocast") for n in names]


def fetch(fetch_bin, endpoint, name, bandwidth, log_path):
    cmd = [fetch_bin, endpoint, name, "--bandwidth", bandwidth, "--log", log_path, "--quiet"]
    subprocess.run(cmd, check=True, timeout=600, stdout=subprocess.DEVNULL)
    with open(log_path) as f:
        return [{k: float(v) for k, v in row.items()} for row in csv.DictReader(f)]


def table_times(rows):
    """(base in ms, base in and decoded ms, +20 %, +40 %, +60 % added ms) from one fetch log;
    None where not reached."""
    base = rows[0]
    out = [base["arrival_ms"], base["decoded_ms"]]
    for extra in (0.2, 0.4, 0.6):
        hit = next((r for r in rows if r["significant_fraction"] >= base["significant_fraction"] + extra - 1e-4), None)
        out.append(hit["decoded_ms"] - base["decoded_ms"] if hit else None)
    return out


def fmt(v):
    return "   -" if v is None else f"{v:6.0f}"


def print_table(title, results, with_paper):
    print()
    print(title)
    head = f"{'sequence':<16}{'in':>7}{'base':>7}{'+20%':>7}{'+40%':>7}{'+60%':>7}   {'bytes':>9}"
    if with_paper:
        head += f"   | paper: {'base':>5}{'+20%':>6}{'+40%':>6}{'+60%':>6}"
    print(head)
    for name, (times, nbytes) in results.items():
        line = f"{name:<16}" + "".join(f"{fmt(t):>7}" for t in times) + f"   {nbytes:>9}"
        if with_paper and name in PAPER:
            line += "   |        " + "".join(f"{v:>6}" for v in PAPER[name][1])
        print(line)
    print("(ms; in = the base packet's last byte arrived; base = it is in and decoded (GFT bases rebuilt);")
    print(" +x% = added time until x % more of the")
    print(" coefficients are in and decoded; median of the runs)")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--build", default=os.path.join(REPO, "build"))
    ap.add_argument("--sequences", default="pcow,pdance,chickenCrossing")
    ap.add_argument("--bandwidth", default="4.49M")
    ap.add_argument("--second-bandwidth", default="1M")
    ap.add_argument("--runs", type=int, default=3)
    args = ap.parse_args()
    build = os.path.abspath(args.build)
    server_bin = os.path.join(build, "server", "mocast-server")
    fetch_bin = os.path.join(build, "client", "mocast-fetch")
    for b in (server_bin, fetch_bin):
        if not os.path.exists(b):
            raise SystemExit(f"missing {b}: build the mocast-server and mocast-fetch targets first")
    names = args.sequences.split(",")
    files = encoded_files(build, server_bin, names)
    out = os.path.join(build, "experiments")
    proc, endpoint = start_server(server_bin, files, 600)
    curves = {}
    try:
        for bandwidth in (args.bandwidth, args.second_bandwidth):
            results = {}
            for name in names:
                runs = []
                for run in range(args.runs):
                    rows = fetch(fetch_bin, endpoint, name, bandwidth, os.path.join(out, f"{name}-{bandwidth}-{run}.csv"))
                    runs.append((table_times(rows), rows))
                times = []
                for col in range(5):
                    vals = [r[0][col] for r in runs if r[0][col] is not None]
                    times.append(statistics.median(vals) if vals else None)
                results[name] = (times, int(runs[0][1][-1]["bytes"]))
                curves.setdefault(name, {})[bandwidth] = runs[0][1]
            print_table(f"Table 5 form, {bandwidth}bit/s per session (loopback, {args.runs} runs)", results,
                        bandwidth == args.bandwidth)
    finally:
        stop_server(proc)

    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib missing: run with /usr/bin/python3 for the plots", file=sys.stderr)
        return
    for name, by_rate in curves.items():
        fig, ax = plt.subplots(figsize=(6, 4))
        for bandwidth, rows in by_rate.items():
            t = [r["decoded_ms"] for r in rows]
            kg = [r["kg_reported"] for r in rows]
            ax.step(t, kg, where="post", marker="o", label=f"{bandwidth}bit/s")
        ax.set_yscale("log")
        ax.set_xlabel("time since subscribe (ms)")
        ax.set_ylabel("KG error after the chunk (%)")
        ax.set_title(f"{name}: progressive refinement over a throttled link")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend()
        path = os.path.join(out, f"kg_over_time_{name}.png")
        fig.tight_layout()
        fig.savefig(path, dpi=120)
        plt.close(fig)
        print(f"wrote {path}")


if __name__ == "__main__":
    main()
