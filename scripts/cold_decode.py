#!/usr/bin/python3
"""Cold and warm decode times of whole .mocast files (README, "Times of the 0.5 % encodes").

Encodes each sequence once with `mocast encode --target-kg 0.5` (cached in
<build>/experiments/cold/, redone when older than the mocast binary; the OBJ archives are
unpacked into <build>/test-data/, never into the repository), then runs
tests/bench/bench_decode on it:
  - cold: --runs fresh processes, one decode each (first-touch page faults, fresh allocations,
    the decoder's threads started: what a viewer opening the file pays);
  - warm: one process decoding --runs times; the first decode is dropped.
Prints per sequence the best and median wall time of each and the median minor page faults of
a cold decode. Other jobs on the machine inflate the times: say how loaded it was.

Usage: /usr/bin/python3 scripts/cold_decode.py [--build DIR] [--runs 15] [--sequences pcow]
       [--json]
Exit code 2 when a program is not built, a sequence is missing or a decode fails.
"""
import argparse
import json
import os
import statistics
import subprocess
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import netlab  # noqa: E402


def encoded(build, mocast_bin, name):
    out_dir = os.path.join(build, "experiments", "cold")
    os.makedirs(out_dir, exist_ok=True)
    path = os.path.join(out_dir, name + ".mocast")
    if not os.path.exists(path) or os.path.getmtime(path) < os.path.getmtime(mocast_bin):
        print(f"encoding {name} at KG 0.5 % (once; cached in {out_dir})", file=sys.stderr)
        subprocess.run([mocast_bin, "encode", netlab.unpack(build, name), "-o", path, "--target-kg", "0.5",
                        "--force"], check=True, stdout=subprocess.DEVNULL)
    return path


def decodes(bench_bin, path, repeat):
    run = subprocess.run([bench_bin, path, "--repeat", str(repeat), "--json"], capture_output=True, text=True)
    if run.returncode != 0:
        print(run.stderr.strip() or f"bench_decode exited {run.returncode}", file=sys.stderr)
        sys.exit(2)
    return json.loads(run.stdout)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--build", default=os.path.join(netlab.REPO, "build"))
    ap.add_argument("--runs", type=int, default=15)
    ap.add_argument("--sequences", default="pcow")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    if args.runs < 2:
        ap.error("--runs must be at least 2")
    mocast_bin = netlab.program(args.build, "codec/cli/mocast")
    bench_bin = netlab.program(args.build, "tests/bench/bench_decode")
    rows = []
    for name in args.sequences.split(","):
        path = encoded(args.build, mocast_bin, name)
        cold = [decodes(bench_bin, path, 1)[0] for _ in range(args.runs)]
        warm = decodes(bench_bin, path, args.runs + 1)[1:]
        cold_ms = [d["ms"] for d in cold]
        warm_ms = [d["ms"] for d in warm]
        rows.append({
            "sequence": name, "bytes": os.path.getsize(path), "runs": args.runs,
            "cold_best_ms": min(cold_ms), "cold_median_ms": statistics.median(cold_ms),
            "cold_minor_faults": statistics.median(d["minor_faults"] for d in cold),
            "warm_best_ms": min(warm_ms), "warm_median_ms": statistics.median(warm_ms),
        })
    if args.json:
        print(json.dumps(rows, indent=1))
        return
    print(f"decode_file of the whole stream, {args.runs} runs each; load average {os.getloadavg()[0]:.1f}")
    print(f"{'sequence':<18} {'bytes':>8} {'cold best ms':>13} {'cold median':>12} {'cold faults':>12} "
          f"{'warm best ms':>13} {'warm median':>12}")
    for r in rows:
        print(f"{r['sequence']:<18} {r['bytes']:>8} {r['cold_best_ms']:>13.1f} {r['cold_median_ms']:>12.1f} "
              f"{r['cold_minor_faults']:>12.0f} {r['warm_best_ms']:>13.1f} {r['warm_median_ms']:>12.1f}")


if __name__ == "__main__":
    main()
