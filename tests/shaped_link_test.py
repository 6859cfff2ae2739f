#!/usr/bin/python3
"""ctest: a short stream over a real tbf-shaped link (scripts/netlab.py).

Builds a shaped link (two network namespaces, a veth pair, tbf at --rate on the server -> client
direction, --rtt through the delay relay), serves cow from mocast-server in one namespace and
checks, from the other:
  1. one uncapped session (mocast-load-bench, which does not decode, so the client never holds
     the link back) runs the link within 10 % of the shaped rate: the bytes the bottleneck
     delivered (TCP/IP headers included, which is what tbf meters) over the session's duration;
     its payload goodput is printed beside (about 0.95 of that at full-size packets);
  2. mocast-fetch over the link writes exactly the reconstruction mocast-fetch writes over
     loopback.
Skips (exit 77, with the reason) without root or network namespace support. Bounded: every
process has a timeout and the link is torn down on any failure.

Usage: shaped_link_test.py --build DIR [--rate 2M] [--rtt 20ms]
"""
import argparse
import filecmp
import json
import os
import subprocess
import sys
import tempfile

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "scripts"))
import netlab  # noqa: E402

SKIP = 77


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--build", required=True)
    ap.add_argument("--rate", default="2M")
    ap.add_argument("--rtt", default="20ms")
    ap.add_argument("--sequence", default="pcow")
    args = ap.parse_args()
    build = os.path.abspath(args.build)
    rate = netlab.parse_rate(args.rate)
    reason = netlab.unavailable_reason()
    if reason:
        print(f"SKIP: shaped-link test not run: {reason}")
        return SKIP
    server_bin, fetch_bin = netlab.binaries(build)
    bench_bin = netlab.program(build, "server/mocast-load-bench")
    netlab.install_signal_teardown()
    (path,) = netlab.encoded_files(build, server_bin, [args.sequence])
    failures = []
    with tempfile.TemporaryDirectory(prefix="mocast-shaped-") as tmp:
        with netlab.ShapedLink(rate, rtt_ms=netlab.parse_ms(args.rtt)) as link:
            print(f"link: {link.describe()}")
            _, endpoint = link.start_server(server_bin, ["--quiet", path], timeout_s=120)
            host, port = endpoint.rsplit(":", 1)
            before = link.shaper_stats()
            r = subprocess.run(link.client_cmd([bench_bin, "--host", host, "--port", port, "--name", args.sequence,
                                                "--clients", "1", "--seconds", "0.5", "--bandwidth", "0",
                                                "--grace", "60", "--json"]),
                               capture_output=True, text=True, timeout=90)
            after = link.shaper_stats()
            if r.returncode != 0:
                print(f"FAIL: mocast-load-bench over the link: {r.stdout.strip()} {r.stderr.strip()}")
                return 1
            bench = json.loads(r.stdout)
            goodput = bench["session_mbps_median"] * 1e6
            payload = bench["payload_bytes"]
            duration = payload * 8 / goodput if goodput > 0 else float("inf")
            wire = after["bytes"] - before["bytes"]
            link_rate = wire * 8 / duration
            print(f"one uncapped session: {link_rate / 1e6:.3f} Mbit/s through the bottleneck on a {rate / 1e6:g} "
                  f"Mbit/s link ({link_rate / rate:.3f} of the rate; {wire} bytes in {duration:.2f} s, "
                  f"{after['drops'] - before['drops']} dropped), payload goodput {goodput / 1e6:.3f} Mbit/s")
            if not 0.9 * rate <= link_rate <= 1.1 * rate:
                failures.append(f"link throughput {link_rate / 1e6:.3f} Mbit/s is not within 10 % of "
                                f"{rate / 1e6:g} Mbit/s")

            shaped_out = os.path.join(tmp, "shaped.pc2")
            r = subprocess.run(link.client_cmd([fetch_bin, endpoint, args.sequence, "--quiet", "--out", shaped_out]),
                               capture_output=True, text=True, timeout=90)
            if r.returncode != 0:
                print(f"FAIL: mocast-fetch over the link: {r.stderr.strip()}")
                return 1
            print(f"over the link: {r.stdout.strip()}")

        proc, local = netlab.start_server([server_bin, "--port", "0", "--quiet", path], 120)
        try:
            loop_out = os.path.join(tmp, "loopback.pc2")
            r = subprocess.run([fetch_bin, local, args.sequence, "--quiet", "--out", loop_out], capture_output=True,
                               text=True, timeout=90)
        finally:
            netlab.stop(proc)
        if r.returncode != 0:
            print(f"FAIL: mocast-fetch over loopback: {r.stderr.strip()}")
            return 1
        print(f"over loopback: {r.stdout.strip()}")
        if not filecmp.cmp(shaped_out, loop_out, shallow=False):
            failures.append("the reconstruction over the shaped link differs from the one over loopback")
        else:
            print(f"reconstructions identical ({os.path.getsize(loop_out)} bytes of PC2)")
    for f in failures:
        print(f"FAIL: {f}")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
