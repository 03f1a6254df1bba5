"""UDP link endpoint of the HIL packet link: one non-blocking socket, an encoder, a validating receiver.

:class:`LinkReceiver` turns datagrams into accepted :class:`~flight_sw.hil.packets.Packet` s and counts every
rejection by its reason; it never raises on input.  The checks, in order:

1. source address (``wrong_source``) when the receiver has a list of allowed peers;
2. the codec's checks (:func:`flight_sw.hil.packets.decode`: ``short``, ``long``, ``bad_version``,
   ``unknown_apid``, ``bad_length_field``, ``bad_crc``, ``bad_header``, ``non_finite``, ``bad_field``);
3. APID accepted by this endpoint (``wrong_apid``);
4. sequence, per (source, APID), with 14-bit modular arithmetic and a window of the last ``window`` counts:

   * ahead of the newest by ``d`` (``1 <= d < 8192``): accepted; ``d - 1`` counts become missing (``lost``);
   * equal to the newest, or behind it inside the window and already received: ``duplicate`` (rejected);
   * behind inside the window and never received: ``reordered`` (a late arrival; it fills its gap, so
     ``lost`` goes down by one).  Rejected by default -- a latest-value consumer must not go back in time --
     or delivered with ``accept_late=True``;
   * behind by ``window`` or more, or from before the first packet seen: ``stale`` (rejected).
   * ``resync_after`` packets behind the newest (duplicates of older counts or stale; copies of the newest
     itself do not count) from one source that count up one by one and carry time tags no older than the
     newest packet's mean the sender restarted its counters: the tracker re-baselines on that packet (counted
     in ``resyncs``) and accepts it.  Replayed old packets (older time tags, or counts out of step) never
     re-baseline it.

``lost`` is therefore the net number of sequence counts never received (gaps not filled by late arrivals).

:class:`UdpEndpoint` binds ``127.0.0.1`` by default; binding or sending to any non-loopback address needs
``allow_non_loopback=True`` (the HIL bench is a loopback bench).
"""
from __future__ import annotations

import errno
import ipaddress
import select
import socket
from dataclasses import dataclass

from flight_sw.hil.packets import (MAX_PACKET_SIZE, SEQ_MODULO, SPECS, Packet, PacketEncoder, PacketError, Reason,
                                   decode)

__all__ = ["LinkReceiver", "UdpEndpoint", "SequenceTracker", "LinkError", "REJECT_REASONS", "check_address"]

REJECT_REASONS = tuple(Reason)
_HALF = SEQ_MODULO // 2


class LinkError(OSError):
    """The endpoint cannot be set up (bad address, port in use, non-loopback without permission)."""


def check_address(addr, what: str, allow_non_loopback: bool = False) -> tuple[str, int]:
    """Validate a ``(host, port)`` pair: numeric IPv4, port 0..65535, loopback unless allowed."""
    try:
        host, port = addr
    except (TypeError, ValueError):
        raise LinkError(f"{what}: expected (host, port), got {addr!r}") from None
    try:
        ip = ipaddress.IPv4Address(host)
    except (ipaddress.AddressValueError, ValueError):
        raise LinkError(f"{what}: host must be a numeric IPv4 address, got {host!r}") from None
    if isinstance(port, bool) or not isinstance(port, int) or not 0 <= port <= 65535:
        raise LinkError(f"{what}: port must be an integer in [0, 65535], got {port!r}")
    if not ip.is_loopback and not allow_non_loopback:
        raise LinkError(f"{what}: {host} is not a loopback address (the HIL bench runs on 127.0.0.1; "
                        "pass allow_non_loopback=True to use another interface)")
    return str(ip), port


class SequenceTracker:
    """Sequence state of one (source, APID) stream; :meth:`classify` returns the verdict of one count."""

    __slots__ = ("window", "resync_after", "newest", "newest_time", "bitmap", "span", "behind_run", "run_last",
                 "lost", "resyncs")

    def __init__(self, window: int = 64, resync_after: int = 8):
        if not 1 <= window < _HALF:
            raise ValueError(f"window: must be in [1, {_HALF - 1}], got {window}")
        if resync_after < 1:
            raise ValueError(f"resync_after: must be >= 1, got {resync_after}")
        self.window = window
        self.resync_after = resync_after
        self.newest: int | None = None
        self.newest_time: float | None = None   # time tag of the newest packet (when given)
        self.bitmap = 0          # bit i set: count (newest - i) was received
        self.span = 0            # bits of the bitmap that cover counts since the baseline
        self.behind_run = 0      # consecutive counts of a restarted sender seen behind the newest
        self.run_last: int | None = None
        self.lost = 0
        self.resyncs = 0

    def _reset(self, seq: int, time_s: float | None) -> None:
        self.newest, self.newest_time, self.bitmap, self.span = seq, time_s, 1, 1
        self.behind_run, self.run_last = 0, None

    def _restart_evidence(self, seq: int, time_s: float | None) -> bool:
        """A packet behind the newest counts towards a re-baseline only as the next count of a run
        (``run_last + 1``: a live sender counting from its restart) and, with time tags, not older than the
        newest packet (a restarted sender carries on in time; a replayed old packet does not).  Replays --
        in any order -- therefore never re-baseline the window (tests/unit/flight_sw/hil/test_hil_link.py)."""
        if time_s is not None and self.newest_time is not None and time_s < self.newest_time:
            self.behind_run, self.run_last = 0, None
            return False
        if self.run_last is not None and seq == (self.run_last + 1) % SEQ_MODULO:
            self.behind_run += 1
        else:
            self.behind_run = 1
        self.run_last = seq
        return self.behind_run >= self.resync_after

    def classify(self, seq: int, time_s: float | None = None) -> Reason | None:
        """``None``: a new packet (accept); else the :class:`Reason` (``DUPLICATE``, ``REORDERED``, ``STALE``).
        ``time_s``: the packet's time tag (optional: the resync rule then uses the counts alone)."""
        if self.newest is None:
            self._reset(seq, time_s)
            return None
        d = (seq - self.newest) % SEQ_MODULO
        if 0 < d < _HALF:
            self.lost += d - 1
            self.bitmap = ((self.bitmap << d) | 1) & ((1 << self.window) - 1)
            self.newest = seq
            if time_s is not None:
                self.newest_time = time_s
            self.span = min(self.window, self.span + d)
            self.behind_run, self.run_last = 0, None
            return None
        behind = (SEQ_MODULO - d) % SEQ_MODULO      # 0 for the newest itself
        if behind < self.span and not (self.bitmap >> behind) & 1:
            self.bitmap |= 1 << behind
            self.lost -= 1
            self.behind_run, self.run_last = 0, None
            return Reason.REORDERED
        verdict = Reason.DUPLICATE if behind < self.span else Reason.STALE
        if behind == 0:          # a re-sent copy of the newest packet: never a restart
            return verdict
        if self._restart_evidence(seq, time_s):
            self.resyncs += 1
            self._reset(seq, time_s)
            return None
        return verdict


@dataclass
class _Stream:
    tracker: SequenceTracker
    accepted: int = 0


class LinkReceiver:
    """Validating receiver (no socket): :meth:`process` one datagram -> accepted packet or ``None``.

    ``accept_apids``: APIDs this endpoint consumes (others: ``wrong_apid``).  ``allowed_sources``: iterable of
    ``(host, port)``; port 0 allows any port of that host; ``None`` allows any source.
    """

    def __init__(self, accept_apids, allowed_sources=None, *, window: int = 64, resync_after: int = 8,
                 accept_late: bool = False):
        self.accept_apids = frozenset(int(a) for a in accept_apids)
        unknown = [a for a in self.accept_apids if a not in SPECS]
        if unknown:
            raise ValueError(f"accept_apids: unknown APID(s) {[hex(a) for a in unknown]}")
        self.allowed_sources = None if allowed_sources is None else {(str(h), int(p)) for h, p in allowed_sources}
        self.window, self.resync_after, self.accept_late = window, resync_after, accept_late
        self.rejected = {r.value: 0 for r in REJECT_REASONS}
        self.accepted = {SPECS[a].name: 0 for a in sorted(self.accept_apids)}
        self.datagrams = 0
        self.internal_errors = 0      # decode raised something other than PacketError (a bug; must stay 0)
        self._streams: dict[tuple, _Stream] = {}

    def _source_ok(self, addr) -> bool:
        if self.allowed_sources is None:
            return True
        try:
            host, port = addr[0], addr[1]
        except (TypeError, IndexError):
            return False
        return (host, port) in self.allowed_sources or (host, 0) in self.allowed_sources

    def process(self, data: bytes, addr=None) -> Packet | None:
        self.datagrams += 1
        if not self._source_ok(addr):
            self.rejected[Reason.WRONG_SOURCE.value] += 1
            return None
        try:
            pkt = decode(data)
        except PacketError as exc:
            self.rejected[exc.reason.value] += 1
            return None
        except Exception:   # noqa: BLE001 -- never crash on input; counted, and tests require 0
            self.internal_errors += 1
            return None
        if pkt.apid not in self.accept_apids:
            self.rejected[Reason.WRONG_APID.value] += 1
            return None
        key = (addr[0], addr[1], pkt.apid) if addr is not None else (None, None, pkt.apid)
        st = self._streams.get(key)
        if st is None:
            st = self._streams[key] = _Stream(SequenceTracker(self.window, self.resync_after))
        verdict = st.tracker.classify(pkt.seq, pkt.time_s)
        if verdict is not None:
            self.rejected[verdict.value] += 1
            if not (verdict is Reason.REORDERED and self.accept_late):
                return None
        st.accepted += 1
        self.accepted[pkt.name] += 1
        return pkt

    @property
    def lost(self) -> int:
        return sum(s.tracker.lost for s in self._streams.values())

    @property
    def resyncs(self) -> int:
        return sum(s.tracker.resyncs for s in self._streams.values())

    @property
    def total_rejected(self) -> int:
        return sum(self.rejected.values())

    def stats(self) -> dict:
        return {"datagrams": self.datagrams, "accepted": dict(self.accepted),
                "accepted_total": sum(self.accepted.values()), "rejected": dict(self.rejected),
                "rejected_total": self.total_rejected, "lost": self.lost, "resyncs": self.resyncs,
                "internal_errors": self.internal_errors}


class UdpEndpoint:
    """One non-blocking UDP socket: sends records to ``peer`` (encoded, sequence-counted), receives and validates.

    ``allowed_sources`` defaults to ``[peer]`` when a peer is given (only the peer may talk to us), else any.
    """

    def __init__(self, bind=("127.0.0.1", 0), peer=None, accept_apids=(), allowed_sources="peer", *,
                 allow_non_loopback: bool = False, window: int = 64, resync_after: int = 8,
                 accept_late: bool = False, rcvbuf: int = 1 << 20, start_seq: int = 0):
        self._allow = allow_non_loopback
        bind = check_address(bind, "bind", allow_non_loopback)
        self.peer = check_address(peer, "peer", allow_non_loopback) if peer is not None else None
        if isinstance(allowed_sources, str) and allowed_sources == "peer":
            allowed_sources = [self.peer] if self.peer is not None else None
        self.receiver = LinkReceiver(accept_apids, allowed_sources, window=window, resync_after=resync_after,
                                     accept_late=accept_late)
        self.encoder = PacketEncoder(start_seq)
        self.send_errors = 0
        self.recv_errors = 0
        self.sent_bytes = 0
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, rcvbuf)
            sock.setblocking(False)
            sock.bind(bind)
        except OSError as exc:
            sock.close()
            raise LinkError(f"cannot bind UDP {bind[0]}:{bind[1]}: {exc.strerror or exc}") from None
        self.sock = sock
        self.address = sock.getsockname()

    # ------------------------------------------------------------------------------------------- sending
    def send(self, record, time_s: float, addr=None) -> int:
        """Encode ``record`` (next sequence count of its APID) and send it to ``addr`` or the peer."""
        return self.send_raw(self.encoder.encode(record, time_s), addr)

    def send_raw(self, data: bytes, addr=None) -> int:
        dest = self.peer if addr is None else check_address(addr, "addr", self._allow)
        if dest is None:
            raise LinkError("send: no peer address configured and none given")
        try:
            n = self.sock.sendto(data, dest)
        except OSError as exc:
            if exc.errno in (errno.EAGAIN, errno.EWOULDBLOCK, errno.ECONNREFUSED, errno.ENOBUFS):
                self.send_errors += 1
                return 0
            raise
        self.sent_bytes += n
        return n

    # ------------------------------------------------------------------------------------------- receiving
    def wait(self, timeout_s: float) -> bool:
        """Block up to ``timeout_s`` for the socket to become readable."""
        if timeout_s < 0:
            timeout_s = 0.0
        try:
            r, _, _ = select.select([self.sock], [], [], timeout_s)
        except InterruptedError:  # pragma: no cover - PEP 475 retries, kept for clarity
            return False
        return bool(r)

    def poll(self, max_datagrams: int = 256) -> list[tuple[Packet, tuple]]:
        """Drain up to ``max_datagrams`` pending datagrams; returns the accepted ``(packet, source)`` pairs."""
        out = []
        buf = MAX_PACKET_SIZE + 64       # a longer datagram is truncated to this and rejected as 'long'
        for _ in range(max_datagrams):
            try:
                data, addr = self.sock.recvfrom(buf)
            except (BlockingIOError, InterruptedError):
                break
            except OSError:
                self.recv_errors += 1   # e.g. ECONNREFUSED from an ICMP port-unreachable
                continue
            pkt = self.receiver.process(data, addr)
            if pkt is not None:
                out.append((pkt, addr))
        return out

    def discard_pending(self, max_datagrams: int = 1 << 16) -> int:
        """Drop every datagram queued on the socket, unread (not counted by the receiver); returns how many."""
        n = 0
        while n < max_datagrams:
            try:
                self.sock.recvfrom(MAX_PACKET_SIZE + 64)
            except (BlockingIOError, InterruptedError):
                break
            except OSError:
                self.recv_errors += 1
                continue
            n += 1
        return n

    def receive(self, timeout_s: float, max_datagrams: int = 256) -> list[tuple[Packet, tuple]]:
        """Wait up to ``timeout_s`` for traffic, then :meth:`poll`."""
        if self.wait(timeout_s):
            return self.poll(max_datagrams)
        return []

    # ------------------------------------------------------------------------------------------- life cycle
    def stats(self) -> dict:
        s = self.receiver.stats()
        s.update(sent=dict(self.encoder.sent), sent_bytes=self.sent_bytes, send_errors=self.send_errors,
                 recv_errors=self.recv_errors, address=f"{self.address[0]}:{self.address[1]}")
        return s

    def close(self) -> None:
        if self.sock is not None:
            self.sock.close()
            self.sock = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
