"""Shared pieces of the transmission experiments: running mocast-server and mocast-fetch, and
ShapedLink, a kernel-shaped link between two network namespaces.

Used by scripts/throttle_experiment.py, scripts/shared_link.py and tests/shaped_link_test.py.

ShapedLink: two network namespaces joined by one veth pair. The server's end (10.77.0.1) and the
client's end (10.77.0.2) are the only addresses, so no packet of an experiment touches the host's
own interfaces, and two experiments never see each other.
  - server -> client is shaped by tc tbf at the chosen rate with a tail-drop queue (default
    100 ms at the link rate, at least 16 full-size packets). The shaper sits on the client
    side (the veth's ingress, redirected through an ifb device), so the bottleneck is remote
    from the server's TCP, as a viewer's access link is: the server's congestion control meets
    a real queue and real drops, not the back-pressure of a local qdisc.
  - client -> server is not shaped. With an RTT, the client's packets for the server are routed
    to a tap device and scripts/delay_relay.py sends them on after the delay (this kernel has no
    netem).
Teardown (close(), also through `with`, on exceptions and on SIGINT/SIGTERM once
install_signal_teardown() ran) kills what runs inside and deletes both namespaces; namespaces of
earlier runs whose process is gone are deleted when a new link is made.

Needs root, ip and tc (iproute2), network namespaces, veth, ifb, tbf and the u32 classifier with
the mirred action; unavailable_reason() says what is missing.
"""
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import tarfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(HERE)
DATA = os.path.normpath(os.path.join(REPO, "..", "shared", "data", "obj-sequences"))

SERVER_ADDR = "10.77.0.1"
CLIENT_ADDR = "10.77.0.2"
ETH_FRAME = 1514  # a full-size Ethernet frame on the veth (MTU 1500 + 14)
NS_PREFIX = "mocast-lab-"


def parse_rate(text):
    """'4.49M' -> 4490000.0 bits/s (k, M, G suffixes, as the programs accept)."""
    scale = {"k": 1e3, "K": 1e3, "M": 1e6, "m": 1e6, "G": 1e9, "g": 1e9}
    text = text.strip()
    if text and text[-1] in scale:
        return float(text[:-1]) * scale[text[-1]]
    return float(text)


def parse_ms(text):
    """'40ms' / '40' / '0.04s' -> milliseconds."""
    text = text.strip()
    if text.endswith("ms"):
        return float(text[:-2])
    if text.endswith("s"):
        return float(text[:-1]) * 1000
    return float(text)


def rate_label(bps):
    return f"{bps / 1e6:g}M"


# ------------------------------------------------------------------------------ programs

def program(build, path):
    """The program <build>/<path>; exits 2 when it is not built."""
    full = os.path.join(build, path)
    if not os.path.exists(full):
        print(f"missing {full}: build the {os.path.basename(path)} target first", file=sys.stderr)
        sys.exit(2)
    return full


def binaries(build):
    """Paths of mocast-server and mocast-fetch in `build`; exits 2 when missing."""
    return program(build, "server/mocast-server"), program(build, "client/mocast-fetch")


def unpack(build, name):
    """The OBJ folder of `name` under <build>/test-data (unpacked once, never into the repository)."""
    out = os.path.join(build, "test-data")
    folder = os.path.join(out, name)
    stamp = os.path.join(out, name + ".unpacked")
    if not os.path.exists(stamp):
        archive = os.path.join(DATA, name + ".tar.xz")
        if not os.path.exists(archive):
            print(f"missing {archive}: the shared data is read from ../shared/data", file=sys.stderr)
            sys.exit(2)
        print(f"unpacking {archive} into {out}", file=sys.stderr)
        os.makedirs(out, exist_ok=True)
        with tarfile.open(archive, "r:xz") as tar:
            tar.extractall(out)
        open(stamp, "w").close()
    return folder


def start_server(cmd, timeout_s, stderr=None):
    """Starts a mocast-server command line that has --port 0; returns (process, "host:port") once
    it listens. Exits 2 when it does not. Its log goes to `stderr` (default: ours)."""
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=stderr or sys.stderr, text=True)
    deadline = time.time() + timeout_s
    line = ""
    while time.time() < deadline:
        line = proc.stdout.readline()
        if line.startswith("listening on "):
            return proc, line.split()[-1]
        if proc.poll() is not None:
            break
    proc.kill()
    proc.wait()
    print(f"mocast-server did not start: {line!r}", file=sys.stderr)
    sys.exit(2)


def stop(proc, timeout_s=10):
    """SIGTERM, then SIGKILL after the timeout; waits."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGTERM)
        try:
            proc.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def encoded_files(build, server_bin, names):
    """Encodes the sequences once (by the server itself, --save) into <build>/experiments/encoded
    and returns their paths; a file older than the server binary is redone (format changes)."""
    enc = os.path.join(build, "experiments", "encoded")
    os.makedirs(enc, exist_ok=True)

    def stale(n):
        path = os.path.join(enc, n + ".mocast")
        return not os.path.exists(path) or os.path.getmtime(path) < os.path.getmtime(server_bin)

    missing = [n for n in names if stale(n)]
    for n in missing:
        if os.path.exists(os.path.join(enc, n + ".mocast")):
            os.remove(os.path.join(enc, n + ".mocast"))
    if missing:
        print(f"encoding {', '.join(missing)} (once; cached in {enc})", file=sys.stderr)
        proc, _ = start_server([server_bin, "--port", "0", "--quiet", "--save", enc] +
                               [unpack(build, n) for n in missing], 3600)
        stop(proc)
    return [os.path.join(enc, n + ".mocast") for n in names]


def read_arrivals(path):
    """mocast-fetch --log CSV -> list of dicts of floats."""
    import csv
    with open(path) as f:
        return [{k: float(v) for k, v in row.items()} for row in csv.DictReader(f)]


def jain_index(values):
    """Jain's fairness index (sum x)^2 / (n sum x^2): 1 when all are equal, 1/n when one takes all."""
    values = [v for v in values if v is not None]
    if not values:
        return None
    s2 = sum(v * v for v in values)
    return (sum(values) ** 2) / (len(values) * s2) if s2 > 0 else None


# ------------------------------------------------------------------------------ shaped link

def _run(cmd, check=True):
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=30)
    if check and r.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)}: {r.stderr.strip() or r.stdout.strip()}")
    return r


def _pid_alive(pid):
    try:
        os.kill(pid, 0)
        return True
    except ProcessLookupError:
        return False
    except PermissionError:
        return True


def _delete_namespace(ns):
    r = _run(["ip", "netns", "pids", ns], check=False)
    for p in r.stdout.split():
        try:
            os.kill(int(p), signal.SIGKILL)
        except (ProcessLookupError, ValueError):
            pass
    _run(["ip", "netns", "del", ns], check=False)


def remove_stale_namespaces():
    """Deletes namespaces of earlier runs whose owning process is gone (a run killed with -9)."""
    r = _run(["ip", "netns", "list"], check=False)
    for line in r.stdout.splitlines():
        name = line.split()[0] if line.split() else ""
        m = re.match(re.escape(NS_PREFIX) + r"[sc](\d+)-\d+$", name)
        if m and not _pid_alive(int(m.group(1))):
            _delete_namespace(name)


def unavailable_reason():
    """None when shaped links can be made here, else why not (no root, no ip/tc, no netns, ...)."""
    if os.geteuid() != 0:
        return "shaped links need root (network namespaces, tc); run as root, or use --link app"
    for tool in ("ip", "tc"):
        if shutil.which(tool) is None:
            return f"'{tool}' (iproute2) is not installed; scripts/setup.sh installs it"
    try:
        link = ShapedLink(rate_bps=1e6, rtt_ms=1)
        link.close()
    except (RuntimeError, OSError, subprocess.TimeoutExpired) as e:
        return f"cannot build a shaped link on this kernel: {e}"
    return None


_open_links = []


def install_signal_teardown():
    """SIGTERM and SIGHUP end the program through SystemExit (so `finally` and `with` tear the
    links down); SIGINT already raises KeyboardInterrupt."""
    def handler(signum, frame):
        raise SystemExit(128 + signum)
    signal.signal(signal.SIGTERM, handler)
    signal.signal(signal.SIGHUP, handler)


class ShapedLink:
    _count = 0

    def __init__(self, rate_bps, rtt_ms=0.0, queue_ms=100.0, min_queue_packets=16):
        remove_stale_namespaces()
        ShapedLink._count += 1
        tag = f"{os.getpid()}-{ShapedLink._count}"
        self.server_ns = f"{NS_PREFIX}s{tag}"
        self.client_ns = f"{NS_PREFIX}c{tag}"
        self.rate_bps = rate_bps
        self.rtt_ms = rtt_ms
        self.queue_bytes = int(max(rate_bps / 8 * queue_ms / 1000, min_queue_packets * ETH_FRAME))
        # Two full-size frames of tokens: the link sends at its rate with no burst above it.
        self.burst_bytes = int(max(2 * ETH_FRAME, rate_bps / 8 * 0.001))
        self.procs = []
        self.relay = None
        self._closed = False
        _open_links.append(self)
        try:
            self._build()
        except BaseException:
            self.close()
            raise

    def _build(self):
        s, c = self.server_ns, self.client_ns
        _run(["ip", "netns", "add", s])
        _run(["ip", "netns", "add", c])
        for ns in (s, c):
            _run(["ip", "-n", ns, "link", "set", "lo", "up"])
            # No IPv6 chatter (router solicitations, DAD) on the measured link.
            _run(["ip", "netns", "exec", ns, "sysctl", "-qw", "net.ipv6.conf.all.disable_ipv6=1"], check=False)
            _run(["ip", "netns", "exec", ns, "sysctl", "-qw", "net.ipv6.conf.default.disable_ipv6=1"], check=False)
        _run(["ip", "-n", s, "link", "add", "veth0", "type", "veth", "peer", "name", "veth1", "netns", c])
        _run(["ip", "-n", s, "addr", "add", SERVER_ADDR + "/24", "dev", "veth0"])
        _run(["ip", "-n", c, "addr", "add", CLIENT_ADDR + "/24", "dev", "veth1"])
        _run(["ip", "-n", s, "link", "set", "veth0", "up"])
        _run(["ip", "-n", c, "link", "set", "veth1", "up"])
        mac_s = self._mac(s, "veth0")
        mac_c = self._mac(c, "veth1")
        # Static neighbours: no ARP exchange inside the measurements.
        _run(["ip", "-n", s, "neigh", "replace", CLIENT_ADDR, "lladdr", mac_c, "dev", "veth0", "nud", "permanent"])
        _run(["ip", "-n", c, "neigh", "replace", SERVER_ADDR, "lladdr", mac_s, "dev", "veth1", "nud", "permanent"])
        # server -> client: the client side's ingress goes through ifb0, whose tbf is the bottleneck.
        _run(["ip", "-n", c, "link", "add", "ifb0", "type", "ifb"])
        _run(["ip", "-n", c, "link", "set", "ifb0", "up"])
        _run(["tc", "-n", c, "qdisc", "add", "dev", "veth1", "handle", "ffff:", "ingress"])
        _run(["tc", "-n", c, "filter", "add", "dev", "veth1", "parent", "ffff:", "protocol", "all", "u32", "match",
              "u32", "0", "0", "action", "mirred", "egress", "redirect", "dev", "ifb0"])
        _run(["tc", "-n", c, "qdisc", "add", "dev", "ifb0", "root", "tbf", "rate", f"{int(self.rate_bps)}bit",
              "burst", str(self.burst_bytes), "limit", str(self.queue_bytes)])
        if self.rtt_ms > 0:
            self._add_delay(mac_s)

    def _add_delay(self, mac_s):
        c = self.client_ns
        _run(["ip", "-n", c, "tuntap", "add", "dev", "tap0", "mode", "tap"])
        _run(["ip", "-n", c, "link", "set", "tap0", "up"])
        self.relay = subprocess.Popen(
            ["ip", "netns", "exec", c, sys.executable, os.path.join(HERE, "delay_relay.py"), "--tap", "tap0", "--out",
             "veth1", "--delay-ms", str(self.rtt_ms)], stdout=subprocess.PIPE, stderr=sys.stderr, text=True)
        line = self.relay.stdout.readline()
        if line.strip() != "ready":
            raise RuntimeError("the delay relay did not start")
        # Packets for the server leave through the relay's tap; the answers arrive on veth1, so
        # reverse-path filtering must not drop them.
        for key in ("all", "default", "veth1", "tap0"):
            _run(["ip", "netns", "exec", c, "sysctl", "-qw", f"net.ipv4.conf.{key}.rp_filter=0"], check=False)
        _run(["ip", "-n", c, "neigh", "replace", SERVER_ADDR, "lladdr", mac_s, "dev", "tap0", "nud", "permanent"])
        _run(["ip", "-n", c, "route", "add", SERVER_ADDR + "/32", "dev", "tap0"])

    @staticmethod
    def _mac(ns, dev):
        return json.loads(_run(["ip", "-n", ns, "-j", "link", "show", dev]).stdout)[0]["address"]

    # Processes inside.
    def popen_server(self, cmd, **kw):
        p = subprocess.Popen(["ip", "netns", "exec", self.server_ns] + cmd, **kw)
        self.procs.append(p)
        return p

    def start_server(self, server_bin, args, timeout_s=600):
        """mocast-server on the server side, listening on the link; returns (process, "host:port")."""
        proc, endpoint = start_server(["ip", "netns", "exec", self.server_ns, server_bin, "--listen", SERVER_ADDR,
                                       "--port", "0"] + args, timeout_s)
        self.procs.append(proc)
        return proc, endpoint

    def client_cmd(self, cmd):
        return ["ip", "netns", "exec", self.client_ns] + cmd

    def popen_client(self, cmd, **kw):
        p = subprocess.Popen(self.client_cmd(cmd), **kw)
        self.procs.append(p)
        return p

    def shaper_stats(self):
        """The bottleneck's counters: bytes and packets sent, drops, overlimits, backlog."""
        out = json.loads(_run(["tc", "-n", self.client_ns, "-s", "-j", "qdisc", "show", "dev", "ifb0"]).stdout)
        q = out[0]
        return {k: q.get(k, 0) for k in ("bytes", "packets", "drops", "overlimits", "backlog", "qlen")}

    def describe(self):
        return (f"tbf {self.rate_bps / 1e6:g} Mbit/s, queue {self.queue_bytes} B "
                f"({self.queue_bytes * 8 / self.rate_bps * 1000:.0f} ms), burst {self.burst_bytes} B, "
                f"RTT {self.rtt_ms:g} ms" + (" (delay relay)" if self.rtt_ms > 0 else ""))

    def close(self):
        if self._closed:
            return
        self._closed = True
        for p in self.procs:
            if p.poll() is None:
                p.kill()
            try:
                p.wait(timeout=5)
            except subprocess.TimeoutExpired:
                pass
        if self.relay is not None:
            stop(self.relay, 5)
        for ns in (self.client_ns, self.server_ns):
            _delete_namespace(ns)
        if self in _open_links:
            _open_links.remove(self)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False
