#!/usr/bin/python3
"""Delay relay: adds round-trip time to a shaped link where the kernel has no netem.

Runs inside the client's network namespace (scripts/netlab.py starts it). The kernel routes
the client's packets for the server to a tap device; this program reads each Ethernet frame
from the tap, holds it for --delay-ms, and sends it out of the veth end (--out) through an
AF_PACKET socket, in order. The server's packets come back on the veth directly, so the whole
round-trip time sits on the client-to-server leg: for TCP (ACK clock, RTT estimate) and for
request-to-response times that is the same as splitting it between both directions.

Usage: delay_relay.py --tap TAP --out IFACE --delay-ms 40 [--max-frames 100000]
Prints "ready" once the tap is attached; ends on SIGTERM or SIGINT; exit 2 on setup errors.
"""
import argparse
import collections
import fcntl
import os
import select
import signal
import socket
import struct
import sys
import time

TUNSETIFF = 0x400454CA
IFF_TAP = 0x0002
IFF_NO_PI = 0x1000


def open_tap(name):
    fd = os.open("/dev/net/tun", os.O_RDWR)
    fcntl.ioctl(fd, TUNSETIFF, struct.pack("16sH", name.encode(), IFF_TAP | IFF_NO_PI))
    os.set_blocking(fd, False)
    return fd


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--tap", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--delay-ms", type=float, required=True)
    ap.add_argument("--max-frames", type=int, default=100000, help="frames held at most; beyond, new ones drop")
    args = ap.parse_args()
    try:
        tap = open_tap(args.tap)
        out = socket.socket(socket.AF_PACKET, socket.SOCK_RAW)
        out.bind((args.out, 0))
    except OSError as e:
        print(f"delay_relay: cannot attach to {args.tap} / {args.out}: {e}", file=sys.stderr)
        sys.exit(2)

    running = True

    def stop(signum, frame):
        nonlocal running
        running = False

    signal.signal(signal.SIGTERM, stop)
    signal.signal(signal.SIGINT, stop)
    delay = args.delay_ms / 1000.0
    held = collections.deque()  # (due time, frame); a constant delay keeps them in order
    dropped = sent = 0
    print("ready", flush=True)
    while running:
        now = time.monotonic()
        while held and held[0][0] <= now:
            try:
                out.send(held.popleft()[1])
                sent += 1
            except OSError:
                dropped += 1
        timeout = max(0.0, held[0][0] - now) if held else 0.5
        try:
            ready, _, _ = select.select([tap], [], [], timeout)
        except InterruptedError:
            continue
        if not ready:
            continue
        arrived = time.monotonic()
        while True:
            try:
                frame = os.read(tap, 65536)
            except BlockingIOError:
                break
            except OSError:
                running = False
                break
            if len(held) >= args.max_frames:
                dropped += 1
            else:
                held.append((arrived + delay, frame))
    print(f"delay_relay: {sent} frames relayed, {dropped} dropped", file=sys.stderr)


if __name__ == "__main__":
    main()
