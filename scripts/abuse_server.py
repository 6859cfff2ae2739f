#!/usr/bin/env python3
"""mocast-server under abuse, on loopback (issue 17): the cases of the issue one after the
other against one server with its default limits, while a well-behaved mocast-fetch keeps
fetching; prints a table.

    scripts/abuse_server.py [--build build] [--quick] [--only garbage,idle,...] [--list]

Per case: how many connections (or cycles) the attack made, what the server did with them (its
answers and closes, counted), the well-behaved fetches that ran during the case (ok / total;
each one's output compared byte for byte with a reference fetch made before any abuse; median
and worst latency), the server's RSS (before the case, peak during it, after it) and its open
file descriptors before and after (once the attack's connections are gone).

Loopback only: the attacks connect from 127.0.0.0/8 source addresses (the "many addresses"
cases spread over 127.0.x.y, every one of them local). Every loop is bounded in count and time;
the server is started and stopped here (the last case is SIGTERM with 50 sessions streaming).
--quick shortens the long cases (churn 10 s instead of 60, holds of 5 s instead of 20).

Exit status 0 when every case kept every fetch correct, ended with the server's fds back to
where they were and the attack's outcome as expected; 1 otherwise; 2 when the programs are
missing.
"""
import argparse
import os
import random
import selectors
import signal
import socket
import struct
import subprocess
import sys
import tempfile
import threading
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import netlab  # noqa: E402

# ------------------------------------------------------------------ protobuf by hand (mocast.proto)

def varint(n):
    out = bytearray()
    while True:
        b = n & 0x7F
        n >>= 7
        if n:
            out.append(b | 0x80)
        else:
            out.append(b)
            return bytes(out)


def f_varint(field, value):
    return varint(field << 3) + varint(value & (2**64 - 1))


def f_bytes(field, data):
    return varint(field << 3 | 2) + varint(len(data)) + data


def f_double(field, value):
    return varint(field << 3 | 1) + struct.pack("<d", value)


def frame(body):
    return struct.pack(">I", len(body)) + body


def hello(version=1):
    return frame(f_bytes(1, f_varint(1, version)))


def subscribe(name="sample", bandwidth=0, budget=0, target=None, resume=0):
    s = f_bytes(1, name.encode())
    if target is not None:
        s += f_double(2, target)
    if budget:
        s += f_varint(3, budget)
    if bandwidth:
        s += f_varint(6, bandwidth)
    if resume:
        s += f_varint(7, resume)
    return frame(f_bytes(3, s))


KINDS = {1: "welcome", 2: "catalog", 3: "base", 4: "chunk", 5: "end", 6: "error"}
ERRORS = {1: "MALFORMED", 2: "FRAME_TOO_LARGE", 3: "VERSION_MISMATCH", 4: "UNKNOWN_SEQUENCE",
          5: "INVALID_ARGUMENT", 6: "BAD_STATE", 7: "TIMEOUT", 8: "OVERLOADED", 9: "INTERNAL",
          10: "SHUTTING_DOWN"}


def read_varint(b, i):
    n = shift = 0
    while True:
        c = b[i]
        i += 1
        n |= (c & 0x7F) << shift
        shift += 7
        if not c & 0x80:
            return n, i


def describe(body):
    """'welcome', 'base', 'error:OVERLOADED', ... for a ServerMessage body."""
    if not body:
        return "empty"
    tag, i = read_varint(body, 0)
    kind = KINDS.get(tag >> 3, "?")
    if kind != "error":
        return kind
    length, i = read_varint(body, i)
    inner = body[i:i + length]
    j, code = 0, 0
    while j < len(inner):
        t, j = read_varint(inner, j)
        if t & 7 == 0:
            v, j = read_varint(inner, j)
            if t >> 3 == 1:
                code = v
        elif t & 7 == 2:
            ln, j = read_varint(inner, j)
            j += ln
        else:
            break
    return "error:" + ERRORS.get(code, str(code))


def answers(sock, timeout, stop_at_data=True, want=None):
    """The server's messages until it closes, `timeout` passes, `want` messages came, or
    (stop_at_data) stream data comes: a list of describe() strings, 'closed' appended when the
    server closed."""
    out, buf = [], b""
    sock.settimeout(0.2)
    deadline = time.time() + timeout
    while time.time() < deadline:
        try:
            got = sock.recv(65536)
        except socket.timeout:
            continue
        except OSError:
            out.append("closed")
            return out
        if not got:
            out.append("closed")
            return out
        buf += got
        while len(buf) >= 4:
            n = struct.unpack(">I", buf[:4])[0]
            if len(buf) < 4 + n:
                break
            out.append(describe(buf[4:4 + n]))
            buf = buf[4 + n:]
            if stop_at_data and out[-1] in ("base", "chunk"):
                return out
            if want is not None and len(out) >= want:
                return out
    return out


def connect(port, source="127.0.0.1", rcvbuf=0):
    s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    if rcvbuf:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, rcvbuf)
    s.bind((source, 0))
    s.settimeout(5)
    s.connect(("127.0.0.1", port))
    return s


def many_sources(i):
    """The i-th of many loopback source addresses (127.0.x.y, never 127.0.0.1)."""
    return f"127.0.{1 + i // 250}.{1 + i % 250}"


def close_all(socks):
    for s in socks:
        try:
            s.close()
        except OSError:
            pass


# ------------------------------------------------------------------ measuring

class Server:
    def __init__(self, build, inputs):
        self.bin = netlab.program(build, "server/mocast-server")
        self.log = open(os.path.join(build, "abuse_server.log"), "w")
        self.proc, endpoint = netlab.start_server([self.bin, "--port", "0"] + inputs, 600, stderr=self.log)
        self.port = int(endpoint.rsplit(":", 1)[1])
        self.peak = 0
        self._sampling = False

    def log_mark(self):
        self.log.flush()
        return os.path.getsize(self.log.name)

    def close_reasons(self, mark):
        """The close reasons the server logged since `mark` (a log_mark())."""
        out = []
        with open(self.log.name, errors="replace") as f:
            f.seek(mark)
            for line in f:
                i = line.find('close reason="')
                if i >= 0:
                    out.append(line[i + 14:line.find('"', i + 14)])
        return out

    def rss_mib(self):
        try:
            with open(f"/proc/{self.proc.pid}/status") as f:
                for line in f:
                    if line.startswith("VmRSS:"):
                        return int(line.split()[1]) / 1024
        except OSError:
            pass
        return 0.0

    def fds(self):
        try:
            return len(os.listdir(f"/proc/{self.proc.pid}/fd"))
        except OSError:
            return -1

    def sample_peak(self):
        self.peak = self.rss_mib()
        self._sampling = True

        def loop():
            while self._sampling:
                self.peak = max(self.peak, self.rss_mib())
                time.sleep(0.05)
        threading.Thread(target=loop, daemon=True).start()

    def stop_sampling(self):
        self._sampling = False
        return self.peak

    def settled_fds(self, baseline, timeout=15):
        """The fd count once it is back at `baseline` (or after `timeout`): closed sessions go
        at their next event."""
        deadline = time.time() + timeout
        n = self.fds()
        while n > baseline and time.time() < deadline:
            time.sleep(0.2)
            n = self.fds()
        return n


class Fetcher:
    """mocast-fetch in a loop while a case runs; every output compared with the reference."""

    def __init__(self, build, port, workdir):
        self.bin = netlab.program(build, "client/mocast-fetch")
        self.port = port
        self.workdir = workdir
        self.reference = self._fetch_once(os.path.join(workdir, "reference.pc2"))[1]
        if self.reference is None:
            print("abuse_server: the reference fetch failed before any abuse", file=sys.stderr)
            sys.exit(1)
        self.results = []
        self._running = False

    def _fetch_once(self, out):
        start = time.time()
        try:
            r = subprocess.run([self.bin, f"127.0.0.1:{self.port}", "sample", "--out", out, "--force", "--quiet",
                                "--retries", "0"], capture_output=True, timeout=60)
        except subprocess.TimeoutExpired:
            return time.time() - start, None
        if r.returncode != 0:
            return time.time() - start, None
        with open(out, "rb") as f:
            return time.time() - start, f.read()

    def start(self):
        self.results = []
        self._running = True

        def loop():
            out = os.path.join(self.workdir, "fetch.pc2")
            while self._running:
                seconds, data = self._fetch_once(out)
                self.results.append((data is not None and data == self.reference, seconds))
                time.sleep(0.1)
        self.thread = threading.Thread(target=loop, daemon=True)
        self.thread.start()

    def stop(self):
        self._running = False
        self.thread.join()
        return self.results


# ------------------------------------------------------------------ the cases

def count(outcomes):
    """'error:MALFORMED+closed x200' style summary of per-connection outcome lists."""
    tally = {}
    for o in outcomes:
        key = "+".join(o) if o else "nothing"
        tally[key] = tally.get(key, 0) + 1
    return ", ".join(f"{k} x{v}" for k, v in sorted(tally.items(), key=lambda kv: -kv[1]))


def one_shot(port, payload, n, expect, want=None):
    """n connections sending `payload`; each one's answers (up to `want` messages)."""
    outcomes = []
    for i in range(n):
        s = connect(port)
        try:
            s.sendall(payload)
            outcomes.append(answers(s, 5, want=want))
        except OSError:
            outcomes.append(["closed"])
        finally:
            s.close()
    ok = all(expect(o) for o in outcomes)
    return n, count(outcomes), ok


def case_garbage(port, args):
    return one_shot(port, b"\x00\x00\x00\x08" + bytes(random.getrandbits(8) | 0x80 for _ in range(8)), 200,
                    lambda o: "error:MALFORMED" in o and o[-1] == "closed")


def case_huge_length(port, args):
    return one_shot(port, b"\xff\xff\xff\xff", 200, lambda o: o[:1] == ["error:FRAME_TOO_LARGE"])


def case_truncated(port, args):
    outcomes = []
    for i in range(200):
        s = connect(port)
        s.sendall(hello() + struct.pack(">I", 100) + b"\x0a" * 10)
        s.close()  # the body is never finished
        outcomes.append(["sent 10 of 100"])
    return 200, "closed inside a frame x200 (the server logs each)", True


def case_wrong_version(port, args):
    return one_shot(port, hello(99), 200, lambda o: o[:1] == ["error:VERSION_MISMATCH"])


def case_unknown_name(port, args):
    return one_shot(port, hello() + subscribe("no-such-sequence"), 200,
                    lambda o: o[:2] == ["welcome", "error:UNKNOWN_SEQUENCE"], want=2)


def case_resume_beyond(port, args):
    return one_shot(port, hello() + subscribe(resume=10**6), 200,
                    lambda o: o[:2] == ["welcome", "error:INVALID_ARGUMENT"], want=2)


def case_bad_settings(port, args):
    bad = [subscribe(target=-1.0), subscribe(target=float("nan")), subscribe(target=float("inf")),
           subscribe(bandwidth=1)]
    fine = [subscribe(budget=2**64 - 1), subscribe(bandwidth=2**64 - 1)]
    outcomes, ok = [], True
    for i in range(200):
        payload = (bad + fine)[i % 6]
        s = connect(port)
        s.sendall(hello() + payload)
        o = answers(s, 5, want=2)
        s.close()
        outcomes.append(o)
        want = "error:INVALID_ARGUMENT" if i % 6 < 4 else "base"
        ok = ok and len(o) >= 2 and o[1] == want
    return 200, count(outcomes), ok


def subscribed(port, n, bandwidth):
    """n connections that said Hello and subscribed to the sample at `bandwidth` bits/s."""
    socks = []
    for i in range(n):
        s = connect(port)
        s.sendall(hello() + subscribe(bandwidth=bandwidth))
        socks.append(s)
    return socks


def case_dribble(port, args):
    """Clients that subscribe and then dribble a frame header one byte a second."""
    n = 10
    socks = subscribed(port, n, 100_000)
    start = time.time()
    closed_at = {}
    sel = selectors.DefaultSelector()
    for s in socks:
        s.setblocking(False)
        sel.register(s, selectors.EVENT_READ)
    next_byte = start
    dribble = b"\x00\x00\x01\x00" + b"\x0a" * 256  # a frame of 256 bytes, a byte a second
    sent = 0
    while len(closed_at) < n and time.time() - start < 40:
        if time.time() >= next_byte:
            for s in socks:
                if s not in closed_at:
                    try:
                        s.send(dribble[sent:sent + 1])
                    except OSError:
                        closed_at[s] = time.time() - start
            sent += 1
            next_byte += 1.0
        for key, _ in sel.select(timeout=0.1):
            try:
                if not key.fileobj.recv(65536):
                    closed_at.setdefault(key.fileobj, time.time() - start)
            except OSError:
                closed_at.setdefault(key.fileobj, time.time() - start)
        for s in socks:
            if s in closed_at:
                try:
                    sel.unregister(s)
                except (KeyError, ValueError):
                    pass
    close_all(socks)
    times = sorted(closed_at.values())
    ok = len(times) == n and times[-1] < 20
    return n, f"{len(times)} of {n} cut off, after {times[0]:.1f}-{times[-1]:.1f} s" if times else "none cut off", ok


def case_never_reads(port, args, server):
    """Subscribers that never read. The client cannot see the close (the server's FIN waits
    behind the data it does not take), so the server's log tells."""
    n = 20
    mark = server.log_mark()
    socks = [connect(port, rcvbuf=4096) for _ in range(n)]
    for s in socks:
        s.sendall(hello() + subscribe())
    start = time.time()
    closed = 0
    while closed < n and time.time() - start < 40:
        time.sleep(0.5)
        closed = sum(1 for r in server.close_reasons(mark) if "stopped reading" in r or "bit/s over" in r)
    seconds = time.time() - start
    close_all(socks)
    return n, f"{closed} of {n} closed by the server within {seconds:.1f} s", closed == n


def hold(port, n, payload, seconds, sources=False):
    socks = []
    for i in range(n):
        s = connect(port, many_sources(i) if sources else "127.0.0.1")
        s.sendall(payload)
        socks.append(s)
    time.sleep(seconds)
    refused = 0
    for s in socks:
        s.setblocking(False)
        try:
            data = s.recv(65536)
            if not data:
                refused += 1
        except BlockingIOError:
            pass
        except OSError:
            refused += 1
    close_all(socks)
    return refused


def case_idle(port, args):
    seconds = 5 if args.quick else 20
    refused = hold(port, 1000, hello(), seconds, sources=True)
    return 1000, f"from 1,000 addresses, held {seconds} s, {refused} closed by the server", True


def case_one_address(port, args):
    """1,000 connections from one address (not the fetch's): the per-address limit."""
    seconds = 5 if args.quick else 20
    socks, refused = [], 0
    for i in range(1000):
        s = connect(port, "127.0.0.2")
        s.sendall(hello())
        socks.append(s)
    time.sleep(seconds)
    for s in socks:
        o = answers(s, 0.05, want=2)
        if any(x == "error:OVERLOADED" for x in o):
            refused += 1
    close_all(socks)
    return 1000, f"from 127.0.0.2: {1000 - refused} held, {refused} OVERLOADED", refused > 0


def case_churn(port, args):
    seconds = 10 if args.quick else 60
    cycles = [0, 0]
    end = time.time() + seconds

    def loop(k):
        while time.time() < end:
            try:
                s = connect(port)
                s.close()
                cycles[k] += 1
            except OSError:
                time.sleep(0.01)
    threads = [threading.Thread(target=loop, args=(k,)) for k in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    return sum(cycles), f"{sum(cycles)} connect/close cycles in {seconds} s", True


def case_announce(port, args, server):
    seconds = 5 if args.quick else 15
    before = server.rss_mib()
    refused = hold(port, 1000, hello() + b"\x00\x10\x00\x00", seconds, sources=True)
    return 1000, f"from 1,000 addresses, 1 MiB announced each (1000 MiB in all), RSS +{server.peak - before:.0f} " \
                 f"MiB at most, {refused} closed by the server", server.peak - before < 100


def case_slow_flood(port, args):
    """4,100 sessions at the minimum rate from 4,100 addresses, reading: slow sessions may take
    all but the reserved slots, so a fetch still gets in."""
    seconds = 5 if args.quick else 20
    n = 4100
    socks, outcomes = [], {"streaming": 0, "OVERLOADED": 0, "other": 0}
    sel = selectors.DefaultSelector()
    for i in range(n):
        try:
            s = connect(port, many_sources(i))
            s.sendall(hello() + subscribe(bandwidth=16_000))
            s.setblocking(False)
            sel.register(s, selectors.EVENT_READ)
            socks.append(s)
        except OSError:
            outcomes["other"] += 1
    heads = {}
    end = time.time() + seconds
    while time.time() < end:
        for key, _ in sel.select(timeout=0.2):
            s = key.fileobj
            try:
                data = s.recv(65536)
            except OSError:
                data = b""
            if s not in heads:
                heads[s] = b""
            if len(heads[s]) < 64:
                heads[s] += data
            if not data:
                sel.unregister(s)
    for s in socks:
        buf = heads.get(s, b"")
        kinds = []
        while len(buf) >= 4:
            ln = struct.unpack(">I", buf[:4])[0]
            if len(buf) < 4 + ln:
                kinds.append("data")
                break
            kinds.append(describe(buf[4:4 + ln]))
            buf = buf[4 + ln:]
        if "error:OVERLOADED" in kinds:
            outcomes["OVERLOADED"] += 1
        elif len(kinds) >= 2:
            outcomes["streaming"] += 1
        else:
            outcomes["other"] += 1
    close_all(socks)
    text = f"{outcomes['streaming']} streamed, {outcomes['OVERLOADED']} OVERLOADED, {outcomes['other']} other"
    return n, text, outcomes["OVERLOADED"] > 0


def case_sigterm(port, args, server):
    n = 50
    socks = subscribed(port, n, 1_000_000)
    time.sleep(1.0)
    start = time.time()
    server.proc.send_signal(signal.SIGTERM)
    try:
        rc = server.proc.wait(timeout=10)
    except subprocess.TimeoutExpired:
        server.proc.kill()
        rc = "killed"
    seconds = time.time() - start
    close_all(socks)
    return n, f"exit {rc} {seconds:.2f} s after SIGTERM", rc == 0 and seconds < 3


CASES = [
    ("garbage", case_garbage, "garbage bytes after a small length"),
    ("huge-length", case_huge_length, "length prefix 0xFFFFFFFF"),
    ("truncated", case_truncated, "a frame body cut short"),
    ("wrong-version", case_wrong_version, "Hello of protocol version 99"),
    ("unknown-name", case_unknown_name, "Subscribe to an unknown name"),
    ("resume-beyond", case_resume_beyond, "resume_from_chunk 1e6"),
    ("bad-settings", case_bad_settings, "target_kg -1/NaN/inf, 1 bit/s; budget and rate 2^64-1"),
    ("dribble", case_dribble, "subscribe, then one byte per second"),
    ("never-reads", case_never_reads, "subscribe uncapped, never read (4 KB receive buffer)"),
    ("idle", case_idle, "1,000 idle connections"),
    ("one-address", case_one_address, "1,000 connections from one address"),
    ("churn", case_churn, "connect/disconnect churn"),
    ("announce", case_announce, "1,000 connections announcing a 1 MiB frame, nothing more"),
    ("slow-flood", case_slow_flood, "4,100 sessions at the 16 kbit/s minimum from 4,100 addresses"),
    ("sigterm", case_sigterm, "SIGTERM with 50 sessions streaming"),
]


def tally_reasons(reasons):
    """'client closed the connection x200; ...': the three commonest, numbers as N (the
    well-behaved fetches' own sessions are among them)."""
    import re
    tally = {}
    for r in reasons:
        key = re.sub(r"[0-9]+(\.[0-9]+)?", "N", r)
        tally[key] = tally.get(key, 0) + 1
    top = sorted(tally.items(), key=lambda kv: -kv[1])[:3]
    return "; ".join(f"{k} x{v}" for k, v in top) or "-"


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--build", default="build")
    ap.add_argument("--quick", action="store_true", help="shorter holds and churn")
    ap.add_argument("--only", default="", help="comma-separated case names")
    ap.add_argument("--list", action="store_true")
    ap.add_argument("inputs", nargs="*", help="what the server serves (default: the built-in sample)")
    args = ap.parse_args()
    if args.list:
        for name, _, what in CASES:
            print(f"{name:14s} {what}")
        return 0
    chosen = [c for c in CASES if not args.only or c[0] in args.only.split(",")]
    # The flood cases need ~4,200 descriptors here and in the server.
    import resource
    soft, hard = resource.getrlimit(resource.RLIMIT_NOFILE)
    want = min(hard, 20000)
    if soft < want:
        resource.setrlimit(resource.RLIMIT_NOFILE, (want, hard))
    server = Server(args.build, args.inputs)
    work = tempfile.mkdtemp(prefix="mocast-abuse-")
    fetcher = Fetcher(args.build, server.port, work)
    print(f"server pid {server.proc.pid} on 127.0.0.1:{server.port}, default limits; "
          f"load average {os.getloadavg()[0]:.1f} ({os.cpu_count()} cores)")
    rows, all_ok = [], True
    base_fds = server.fds()
    for name, fn, what in chosen:
        rss_before, fds_before = server.rss_mib(), server.settled_fds(base_fds)
        mark = server.log_mark()
        server.sample_peak()
        fetcher.start()
        started = time.time()
        if name in ("announce", "sigterm", "never-reads"):
            n, result, ok = fn(server.port, args, server)
        else:
            n, result, ok = fn(server.port, args)
        if name != "sigterm":
            time.sleep(max(0.0, 2.0 - (time.time() - started)))  # at least one fetch overlaps
        fetches = fetcher.stop()
        peak = server.stop_sampling()
        if name == "sigterm":
            fds_after, rss_after = "-", 0.0
        else:
            fds_after = server.settled_fds(fds_before)
        rss_after = server.rss_mib() if name != "sigterm" else 0.0
        good = sum(1 for f in fetches if f[0])
        lat = sorted(f[1] for f in fetches)
        median = lat[len(lat) // 2] if lat else float("nan")
        worst = lat[-1] if lat else float("nan")
        # The SIGTERM case ends the server: the fetch running then is cut off, by design.
        fetch_ok = good == len(fetches) if name != "sigterm" else True
        fd_ok = name == "sigterm" or fds_after <= fds_before
        row_ok = ok and fetch_ok and fd_ok and len(fetches) > 0
        all_ok = all_ok and row_ok
        closes = tally_reasons(server.close_reasons(mark))
        rows.append((name, n, result, closes, f"{good}/{len(fetches)}", f"{median:.2f}", f"{worst:.2f}",
                     f"{rss_before:.0f}/{peak:.0f}/{rss_after:.0f}", f"{fds_before}/{fds_after}",
                     "ok" if row_ok else "FAIL"))
        print(f"  {name}: {result}; fetches {good}/{len(fetches)}, median {median:.2f} s", flush=True)
    if server.proc.poll() is None:
        netlab.stop(server.proc)
    print()
    print("| case | count | result | server's closes (top 3) | fetches ok | fetch median s | fetch max s "
          "| server RSS MiB before/peak/after | server fds before/after | |")
    print("|---|---:|---|---|---:|---:|---:|---|---|---|")
    for r in rows:
        print("| " + " | ".join(str(x) for x in r) + " |")
    print(f"\nload average at the end {os.getloadavg()[0]:.1f}; server log: {server.log.name}")
    return 0 if all_ok else 1


if __name__ == "__main__":
    sys.exit(main())
