"""Fault profiles of the HIL proxy (TOML) and the per-direction fault channel (pure, seeded, socket-free).

Profile TOML (``ground_sim/data/fault_profiles/<name>.toml``)::

    [profile]
    name = "loss"
    description = "..."
    seed = 1                      # the whole run's faults follow from it
    [profile.sensor]              # plant -> flight software
    loss_probability = 0.05
    [profile.command]             # flight software -> plant
    loss_probability = 0.05

Fields of a direction (all optional; the defaults inject nothing):

=========================  ====================================================================================
``loss_probability``       independent drop probability per packet
``burst_probability``      per packet: probability that a loss burst starts (this packet and the next ones)
``burst_length_min/max``   packets dropped per burst, uniform integer in [min, max]
``corrupt_probability``    per packet: flip ``corrupt_bits`` distinct random bits (the CRC then fails)
``duplicate_probability``  per packet: deliver it twice
``reorder_probability``    per packet: hold it back and deliver it right after the next packet (if none comes
                           within ``reorder_max_hold_s`` it goes out alone, counted ``reorder_expired``)
``delay_s`` / ``jitter_s`` added latency ``delay_s + U(-jitter_s, +jitter_s)`` (clipped at 0); with
                           ``preserve_order = true`` (default) jitter never reorders packets
``stalls``                 ``[{at_s = T, duration_s = D}]``: the link freezes; ``stall_mode = "hold"`` delivers
                           the held packets at the end, ``"drop"`` drops everything inside the window
``restarts``               ``[{at_s = T, duration_s = D}]``: the *sending side* restarts: nothing for ``D`` s,
                           then its packets carry sequence counts renumbered from 0 (header rewritten, CRC
                           recomputed only when it was valid): the receiver must resynchronise
=========================  ====================================================================================

A real process restart (not emulated by the proxy; done by ``rlv hil run``)::

    [profile.restart]
    process = "fsw"               # the flight-software process is SIGKILLed and respawned (cold)
    at_s = 40.0                   # mission s after the flight started

Only the flight software can restart meaningfully: the plant is the truth, a plant restart loses the state.

Times ``T`` count from the proxy's time origin: the first packet from the flight software (its first command
starts the flight, so ``T`` is close to mission time).  Random decisions come from one
generator per direction seeded by ``(seed, direction)``, drawn in a fixed order for every packet (six uniforms,
plus the burst length / bit positions when used), so the same packet sequence gets the same faults; only the
stall/restart windows and the delay release depend on arrival times.
"""
from __future__ import annotations

import heapq
import random
import struct
from dataclasses import dataclass, field
from pathlib import Path

from gnc.config import ConfigError, build, data_path, read_toml, require

__all__ = ["Window", "DirectionFaults", "ProcessRestart", "FaultProfile", "FaultChannel", "load_profile", "profile_path",
           "list_profiles", "PROFILE_DIR"]

PROFILE_DIR = data_path("fault_profiles", "ground_sim")



@dataclass(frozen=True)
class Window:
    at_s: float
    duration_s: float

    def validate(self):
        require(self.at_s >= 0, f"at_s: must be >= 0, got {self.at_s}")
        require(self.duration_s > 0, f"duration_s: must be > 0, got {self.duration_s}")


def _prob(name, v):
    require(0.0 <= v <= 1.0, f"{name}: must be a probability in [0, 1], got {v}")


@dataclass(frozen=True)
class DirectionFaults:
    loss_probability: float = 0.0
    burst_probability: float = 0.0
    burst_length_min: int = 1
    burst_length_max: int = 1
    corrupt_probability: float = 0.0
    corrupt_bits: int = 1
    duplicate_probability: float = 0.0
    reorder_probability: float = 0.0
    reorder_max_hold_s: float = 0.05
    delay_s: float = 0.0
    jitter_s: float = 0.0
    preserve_order: bool = True
    stalls: tuple[Window, ...] = ()
    stall_mode: str = "hold"
    restarts: tuple[Window, ...] = ()

    def validate(self):
        for n in ("loss_probability", "burst_probability", "corrupt_probability", "duplicate_probability",
                  "reorder_probability"):
            _prob(n, getattr(self, n))
        require(1 <= self.burst_length_min <= self.burst_length_max,
                 f"burst_length_min/max: need 1 <= min <= max, got {self.burst_length_min}, {self.burst_length_max}")
        require(1 <= self.corrupt_bits <= 64, f"corrupt_bits: must be in [1, 64], got {self.corrupt_bits}")
        require(self.reorder_max_hold_s > 0, f"reorder_max_hold_s: must be > 0, got {self.reorder_max_hold_s}")
        require(self.delay_s >= 0, f"delay_s: must be >= 0, got {self.delay_s}")
        require(self.jitter_s >= 0, f"jitter_s: must be >= 0, got {self.jitter_s}")
        require(self.stall_mode in ("hold", "drop"), f"stall_mode: expected 'hold' or 'drop', got {self.stall_mode!r}")

    @property
    def active(self) -> bool:
        return self != DirectionFaults()


@dataclass(frozen=True)
class ProcessRestart:
    """A real process restart, done by the harness (``rlv hil run``), not by the proxy: the flight-software
    process is killed (SIGKILL, its whole process group: the guidance worker too) ``at_s`` seconds of mission
    time after the flight started, and a new one is spawned with the same arguments; it comes up cold."""
    process: str = ""          # "" (none) | "fsw"
    at_s: float = 0.0

    def validate(self):
        require(self.process in ("", "fsw"),
                 f"restart.process: expected 'fsw' (or nothing), got {self.process!r}"
                 + (" -- a plant restart is not meaningful: the plant is the truth, its state (the vehicle "
                    "in flight) would be lost" if self.process == "plant" else ""))
        require(self.process == "" or self.at_s > 0, f"restart.at_s: must be > 0, got {self.at_s}")

    @property
    def active(self) -> bool:
        return self.process != ""


@dataclass(frozen=True)
class FaultProfile:
    name: str
    description: str = ""
    seed: int = 0
    sensor: DirectionFaults = field(default_factory=DirectionFaults)    # plant -> flight software
    command: DirectionFaults = field(default_factory=DirectionFaults)   # flight software -> plant
    restart: ProcessRestart = field(default_factory=ProcessRestart)     # a real process restart (harness)

    def validate(self):
        require(self.name != "", "name: must not be empty")
        require(self.seed >= 0, f"seed: must be >= 0, got {self.seed}")


def profile_path(name_or_path) -> Path:
    """A profile file, or a shipped profile by name (``loss`` -> ``ground_sim/data/fault_profiles/loss.toml``)."""
    p = Path(name_or_path)
    if p.suffix == ".toml" or p.exists():
        return p
    shipped = PROFILE_DIR / f"{name_or_path}.toml"
    if not shipped.is_file():
        raise ConfigError(f"fault profile {name_or_path!r}: no such file and no shipped profile of that name "
                          f"(shipped: {', '.join(list_profiles())})")
    return shipped


def list_profiles() -> list[str]:
    return sorted(p.stem for p in Path(PROFILE_DIR).glob("*.toml"))


def load_profile(name_or_path, seed: int | None = None) -> FaultProfile:
    """Load and validate a profile; ``seed`` overrides the file's.  Errors name the file and field."""
    path = profile_path(name_or_path)
    raw = read_toml(path)
    if set(raw) != {"profile"}:
        raise ConfigError(f"{path}: expected exactly one top-level table [profile], got {sorted(raw)}")
    try:
        prof = build(FaultProfile, raw["profile"], "profile")
    except ConfigError as exc:
        raise ConfigError(f"{path}: {exc}") from None
    if seed is not None:
        import dataclasses
        prof = dataclasses.replace(prof, seed=int(seed))
        prof.validate()
    return prof


# ------------------------------------------------------------------------------------------------ channel
_STATS = ("received", "sent", "dropped", "dropped_random", "dropped_burst", "dropped_stall", "dropped_restart",
          "corrupted", "duplicated", "reordered", "reorder_expired", "delayed", "stalled", "renumbered",
          "pending_at_exit")


class FaultChannel:
    """Fault injection of one direction.  ``submit(data, now)`` schedules, ``due(now)`` releases in order.

    ``now`` is the proxy's channel time in seconds; stall / restart windows count from ``origin`` (set by the
    proxy when the flight starts; ``None``: no window is active yet).  The channel never looks at a clock.
    """

    def __init__(self, name: str, faults: DirectionFaults, seed: int, stream: int):
        self.name = name
        self.f = faults
        self.rng = random.Random(int(seed) * 1_000_003 + int(stream))
        self.stats = {k: 0 for k in _STATS}
        self.added_delay_s_sum = 0.0
        self.added_delay_s_max = 0.0
        self._heap: list = []
        self._order = 0
        self._last_release = -1.0
        self._burst_left = 0
        self._held: tuple | None = None      # (data, hold deadline)
        self._restart_seq: dict[int, int] | None = None
        self._restarts_done = 0
        self.origin: float | None = 0.0      # channel time at which the windows' clock starts (None: not yet)

    # ---------------------------------------------------------------------------------------- windows
    def _in(self, windows, now):
        """The window active at channel time ``now`` (window times count from ``origin``; none before it)."""
        if self.origin is None:
            return None
        t = now - self.origin
        for w in windows:
            if w.at_s <= t < w.at_s + w.duration_s:
                return w
        return None

    def _renumber(self, data: bytes) -> bytes:
        """Rewrite the 14-bit sequence count (per APID, from 0), as a restarted sender would."""
        if len(data) < 8 or data[0] >> 5 != 0:
            return data
        from flight_sw.hil.packets import crc16_ccitt
        w0, w1 = struct.unpack_from(">HH", data, 0)
        apid = w0 & 0x7FF
        seq = self._restart_seq.get(apid, 0)
        self._restart_seq[apid] = (seq + 1) % (1 << 14)
        crc_ok = crc16_ccitt(data[:-2]) == int.from_bytes(data[-2:], "big")
        buf = bytearray(data)
        struct.pack_into(">H", buf, 2, (w1 & 0xC000) | seq)
        if crc_ok:
            struct.pack_into(">H", buf, len(buf) - 2, crc16_ccitt(bytes(buf[:-2])))
        self.stats["renumbered"] += 1
        return bytes(buf)

    # ---------------------------------------------------------------------------------------- pipeline
    def _push(self, t_release: float, data: bytes) -> None:
        heapq.heappush(self._heap, (t_release, self._order, data))
        self._order += 1

    def submit(self, data: bytes, now: float) -> None:
        f, st, rng = self.f, self.stats, self.rng
        st["received"] += 1
        # fixed draws per packet (reproducibility does not depend on which faults fire)
        u_loss, u_burst, u_corrupt, u_dup, u_reorder, u_jitter = (rng.random() for _ in range(6))
        # restart of the sending side: silent for the window, then renumbered for the rest of the run
        w = self._in(f.restarts, now)
        if w is not None:
            self._restart_seq = {}             # counts restart at 0 after the down time
            st["dropped"] += 1
            st["dropped_restart"] += 1
            return
        if self._restart_seq is not None:
            data = self._renumber(data)
        if self._burst_left > 0:
            self._burst_left -= 1
            st["dropped"] += 1
            st["dropped_burst"] += 1
            return
        if u_burst < f.burst_probability:
            self._burst_left = rng.randint(f.burst_length_min, f.burst_length_max) - 1
            st["dropped"] += 1
            st["dropped_burst"] += 1
            return
        if u_loss < f.loss_probability:
            st["dropped"] += 1
            st["dropped_random"] += 1
            return
        stall = self._in(f.stalls, now)
        if stall is not None and f.stall_mode == "drop":
            st["dropped"] += 1
            st["dropped_stall"] += 1
            return
        if u_corrupt < f.corrupt_probability and len(data) > 0:
            buf = bytearray(data)
            nbits = min(f.corrupt_bits, len(buf) * 8)
            for bit in rng.sample(range(len(buf) * 8), nbits):
                buf[bit // 8] ^= 1 << (bit % 8)
            data = bytes(buf)
            st["corrupted"] += 1
        delay = f.delay_s
        if f.jitter_s > 0:
            delay += (2.0 * u_jitter - 1.0) * f.jitter_s
        delay = max(delay, 0.0)
        t = now + delay
        if stall is not None:                     # hold mode: out at the end of the stall
            t = max(t, self.origin + stall.at_s + stall.duration_s)
            st["stalled"] += 1
        if f.preserve_order:
            t = max(t, self._last_release)
        if t > now:
            st["delayed"] += 1
            self.added_delay_s_sum += t - now
            self.added_delay_s_max = max(self.added_delay_s_max, t - now)
        copies = 2 if u_dup < f.duplicate_probability else 1
        if copies == 2:
            st["duplicated"] += 1
        if self._held is not None:                 # the held packet goes right after this one
            held, _ = self._held
            self._held = None
            for _ in range(copies):
                self._push(t, data)
            self._push(t, held)
            st["reordered"] += 1
            self._last_release = t
            return
        if u_reorder < f.reorder_probability:
            self._held = (data, now + f.reorder_max_hold_s)
            if copies == 2:                        # one copy now, the other held back
                self._push(t, data)
                self._last_release = t
            return
        for _ in range(copies):
            self._push(t, data)
        self._last_release = t

    def due(self, now: float) -> list[bytes]:
        """Packets whose release time has come (in release order)."""
        out = []
        if self._held is not None and now >= self._held[1]:
            self._push(now, self._held[0])
            self._held = None
            self.stats["reorder_expired"] += 1
        if self.f.stall_mode == "hold" and self._in(self.f.stalls, now) is not None:
            return out
        h = self._heap
        while h and h[0][0] <= now:
            out.append(heapq.heappop(h)[2])
        self.stats["sent"] += len(out)
        return out

    def next_due(self) -> float | None:
        """Earliest time something may need releasing (``None``: nothing pending)."""
        cands = []
        if self._heap:
            cands.append(self._heap[0][0])
        if self._held is not None:
            cands.append(self._held[1])
        return min(cands) if cands else None

    @property
    def pending(self) -> int:
        return len(self._heap) + (self._held is not None)

    def report(self) -> dict:
        st = dict(self.stats)
        st["pending_at_exit"] = self.pending
        n = st["delayed"]
        st["added_delay_mean_ms"] = 1e3 * self.added_delay_s_sum / n if n else 0.0
        st["added_delay_max_ms"] = 1e3 * self.added_delay_s_max
        return st

