"""Two hosts on this machine for test/test_cross_host.py: network namespaces of the test's
own, joined by a veth pair (or routed through a slow, lossy userspace link), with
addresses of their own.

Needs root. Everything made here is removed by ``Hosts.close`` (the test calls it in a
``finally``), and ``remove_stale`` removes what a killed run left (its pid is gone).
"""
from __future__ import annotations

import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

PREFIX = 'ulix'                     # namespaces: ulix-<pid>-<tag>-a, -b, -r
NET_AB = '10.231.71'                # the two hosts on one link: .1 (A) and .2 (B)
NET_A, NET_B = '10.231.72', '10.231.73'     # the routed pair: A .2, B .2, router .1
HERE = Path(__file__).resolve().parent


# --- hosts: network namespaces of our own ------------------------------------------------

def _ip(*args: str, check: bool = True) -> subprocess.CompletedProcess:
    r = subprocess.run(['ip', *args], capture_output=True, text=True, timeout=20)
    if check and r.returncode != 0:
        raise RuntimeError(f'ip {" ".join(args)}: {r.stderr.strip()}')
    return r


def why_not() -> str | None:
    """Why two namespaces cannot be made here (None: they can)."""
    if sys.platform != 'linux':
        return 'network namespaces are Linux only'
    if os.geteuid() != 0:
        return 'needs root (ip netns, veth)'
    if shutil.which('ip') is None:
        return "no 'ip' command (iproute2)"
    name = f'{PREFIX}-{os.getpid()}-probe'
    r = _ip('netns', 'add', name, check=False)
    if r.returncode != 0:
        return f'ip netns add is not available: {r.stderr.strip()}'
    _ip('netns', 'del', name, check=False)
    return None


def remove_stale() -> None:
    """Namespaces left by an earlier run of this file that was killed (its pid is gone),
    and what still runs in them (a relay, a node: started by that run), by pid."""
    for line in _ip('netns', 'list', check=False).stdout.splitlines():
        m = re.match(rf'^({PREFIX}-(\d+)-\S+)', line)
        if m and not Path(f'/proc/{m.group(2)}').exists():
            for pid in _ip('netns', 'pids', m.group(1), check=False).stdout.split():
                try:
                    os.kill(int(pid), signal.SIGKILL)
                except (ProcessLookupError, ValueError):
                    pass
            _ip('netns', 'del', m.group(1), check=False)


class Hosts:
    """Two hosts A and B as network namespaces: ``'link'``, a veth pair between them, or
    ``'routed'``, each on its own veth to a router namespace R that passes every packet
    through the lossy relay. Removes everything it made on ``close``."""

    def __init__(self, tag: str, kind: str = 'link'):
        self.kind = kind
        base = f'{PREFIX}-{os.getpid()}-{tag}'
        self.a, self.b, self.r = f'{base}-a', f'{base}-b', f'{base}-r'
        short = f'ux{os.getpid() % 100000}{tag[:1]}'       # interface names <= 15 chars
        self.dev_a, self.dev_b = f'{short}a', f'{short}b'
        self.relay: subprocess.Popen | None = None
        self.router_devs: list[str] = []
        self.relay_log = None
        self.made: list[str] = []
        try:
            self._make(short)
            self._wait_up()
        except BaseException:
            self.close()
            raise

    def _wait_up(self, timeout: float = 10.0) -> None:
        """Until every veth is operationally up. A DDS participant takes the interfaces
        there are when it starts: one started while the fresh link is still down (it comes
        up some 30-100 ms after ``ip link set up``) announces and listens on loopback only,
        and never sees the other host."""
        ends = [(self.a, self.dev_a), (self.b, self.dev_b)] + \
            [(self.r, dev) for dev in self.router_devs]
        deadline = time.monotonic() + timeout
        for ns, dev in ends:
            while 'state UP' not in _ip('-n', ns, 'link', 'show', 'dev', dev).stdout:
                if time.monotonic() > deadline:
                    raise RuntimeError(f'{dev} in {ns} did not come up: '
                                       f'{_ip("-n", ns, "link", "show", "dev", dev).stdout}')
                time.sleep(0.05)

    def _netns(self, name: str) -> None:
        _ip('netns', 'add', name)
        self.made.append(name)
        _ip('-n', name, 'link', 'set', 'lo', 'up')

    def _make(self, short: str) -> None:
        if self.kind == 'link':
            self._netns(self.a)
            self._netns(self.b)
            _ip('link', 'add', self.dev_a, 'netns', self.a, 'type', 'veth',
                'peer', 'name', self.dev_b, 'netns', self.b)
            self.addr_a, self.addr_b = f'{NET_AB}.1', f'{NET_AB}.2'
            for ns, dev, addr in ((self.a, self.dev_a, self.addr_a),
                                  (self.b, self.dev_b, self.addr_b)):
                _ip('-n', ns, 'addr', 'add', f'{addr}/24', 'dev', dev)
                _ip('-n', ns, 'link', 'set', dev, 'up')
            return
        for ns in (self.a, self.b, self.r):
            self._netns(ns)
        self.addr_a, self.addr_b = f'{NET_A}.2', f'{NET_B}.2'
        ra, rb, tun = f'{short}ra', f'{short}rb', f'{short}t'
        self.tun = tun
        self.router_devs = [ra, rb]
        for ns, dev, rdev, net in ((self.a, self.dev_a, ra, NET_A),
                                   (self.b, self.dev_b, rb, NET_B)):
            _ip('link', 'add', dev, 'netns', ns, 'type', 'veth', 'peer', 'name', rdev,
                'netns', self.r)
            _ip('-n', ns, 'addr', 'add', f'{net}.2/24', 'dev', dev)
            _ip('-n', ns, 'link', 'set', dev, 'up')
            _ip('-n', ns, 'route', 'add', 'default', 'via', f'{net}.1')
            _ip('-n', self.r, 'addr', 'add', f'{net}.1/24', 'dev', rdev)
            _ip('-n', self.r, 'link', 'set', rdev, 'up')
        # the router: forwards; what comes in from A or B goes to the tun device (the
        # relay), what the relay writes back is routed by the main table to A or B
        _ip('-n', self.r, 'tuntap', 'add', 'dev', tun, 'mode', 'tun')
        _ip('-n', self.r, 'link', 'set', tun, 'up')
        subprocess.run(['ip', 'netns', 'exec', self.r, 'sysctl', '-qw',
                        'net.ipv4.ip_forward=1', 'net.ipv4.conf.all.rp_filter=0',
                        'net.ipv4.conf.default.rp_filter=0',
                        f'net.ipv4.conf.{tun}.rp_filter=0'], check=True, timeout=20,
                       capture_output=True)
        _ip('-n', self.r, 'route', 'add', 'default', 'dev', tun, 'table', '100')
        for rdev in (ra, rb):
            _ip('-n', self.r, 'rule', 'add', 'iif', rdev, 'lookup', '100')

    def start_relay(self, log: Path, delay: float, jitter: float, loss: float,
                    seed: int = 10) -> None:
        self.relay_log = log
        out = open(log, 'w')
        self.relay = subprocess.Popen(
            ['ip', 'netns', 'exec', self.r, sys.executable, str(HERE / 'lossy_link.py'),
             self.tun, repr(delay), repr(jitter), repr(loss), str(seed)],
            stdout=out, stderr=subprocess.STDOUT)
        out.close()
        deadline = time.monotonic() + 10
        while 'ready' not in log.read_text():
            if self.relay.poll() is not None or time.monotonic() > deadline:
                raise RuntimeError(f'the relay did not start: {log.read_text()}')
            time.sleep(0.05)

    def relay_counts(self) -> dict[str, int]:
        """The relay's packet counts (stops it)."""
        self.stop_relay()
        text = self.relay_log.read_text() if self.relay_log else ''
        found = re.findall(r'lossy_link: in (\d+) dropped (\d+) out (\d+)', text)
        if not found:
            return {}
        n_in, dropped, out = map(int, found[-1])
        return {'in': n_in, 'dropped': dropped, 'out': out}

    def stop_relay(self) -> None:
        if self.relay is not None and self.relay.poll() is None:
            self.relay.terminate()
            try:
                self.relay.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self.relay.kill()
                self.relay.wait(timeout=5)

    def exec_(self, ns: str, **env: str) -> list[str]:
        """The command prefix for a process on host ``ns`` (with extra environment)."""
        return ['ip', 'netns', 'exec', ns] + (['env', *[f'{k}={v}' for k, v in env.items()]]
                                              if env else [])

    def bytes_received(self, ns: str, dev: str) -> int:
        r = _ip('-n', ns, '-s', 'link', 'show', dev)
        lines = r.stdout.splitlines()
        i = next(i for i, line in enumerate(lines) if line.strip().startswith('RX:'))
        return int(lines[i + 1].split()[0])

    def left_over(self) -> list[str]:
        """Our namespaces that still exist (none after ``close``)."""
        names = {self.a, self.b, self.r}
        return [line.split()[0] for line in _ip('netns', 'list', check=False).stdout.splitlines()
                if line.split() and line.split()[0] in names]

    def close(self) -> None:
        self.stop_relay()
        for ns in reversed(self.made):
            _ip('netns', 'del', ns, check=False)
        self.made.clear()
