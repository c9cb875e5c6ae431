"""A slow, lossy link in userspace, for when the `netem` qdisc is not there.

    python lossy_link.py TUN DELAY_S JITTER_S LOSS [SEED]

Run inside a router network namespace whose policy routing sends every forwarded packet
into the tun device TUN (which must exist: ``ip tuntap add dev TUN mode tun``): each IP
packet read from it is dropped with probability LOSS, otherwise written back after
DELAY_S + uniform(-JITTER_S, JITTER_S) seconds, and the kernel forwards it on by its
destination (test/test_cross_host.py sets up the routes). Like netem's ``delay 20ms 5ms
loss 2%``: per packet (an IP fragment is a packet), reordering when the jitter allows.
Stops on SIGTERM/SIGINT and prints ``lossy_link: in N dropped D out W`` (also on
``SIGUSR1``, without stopping).
"""
from __future__ import annotations

import fcntl
import heapq
import os
import random
import select
import signal
import struct
import sys
import time

TUNSETIFF = 0x400454ca
IFF_TUN, IFF_NO_PI = 0x0001, 0x1000


def main(argv: list[str]) -> int:
    name, delay, jitter, loss = argv[0], float(argv[1]), float(argv[2]), float(argv[3])
    rng = random.Random(int(argv[4]) if len(argv) > 4 else None)
    fd = os.open('/dev/net/tun', os.O_RDWR)
    fcntl.ioctl(fd, TUNSETIFF, struct.pack('16sH', name.encode(), IFF_TUN | IFF_NO_PI))
    counts = {'in': 0, 'dropped': 0, 'out': 0}
    stop = []

    def report(*_):
        print('lossy_link: ' + ' '.join(f'{k} {v}' for k, v in counts.items()), flush=True)

    signal.signal(signal.SIGTERM, lambda *_: stop.append(1))
    signal.signal(signal.SIGINT, lambda *_: stop.append(1))
    signal.signal(signal.SIGUSR1, report)
    print(f'lossy_link: {name} delay {delay * 1e3:g} +- {jitter * 1e3:g} ms, loss '
          f'{loss * 100:g} %: ready', flush=True)
    queue: list[tuple[float, int, bytes]] = []
    seq = 0
    while not stop:
        now = time.monotonic()
        while queue and queue[0][0] <= now:
            os.write(fd, heapq.heappop(queue)[2])
            counts['out'] += 1
        timeout = min(max(queue[0][0] - now, 0.0), 0.2) if queue else 0.2
        try:
            ready, _, _ = select.select([fd], [], [], timeout)
        except InterruptedError:
            continue
        for _ in range(64):     # take what is there (a burst), then send what is due
            if not ready:
                break
            packet = os.read(fd, 65536)
            counts['in'] += 1
            if rng.random() < loss:
                counts['dropped'] += 1
            else:
                seq += 1
                heapq.heappush(queue, (time.monotonic() + delay +
                                       rng.uniform(-jitter, jitter), seq, packet))
            ready, _, _ = select.select([fd], [], [], 0)
    report()
    return 0


if __name__ == '__main__':
    sys.exit(main(sys.argv[1:]))
