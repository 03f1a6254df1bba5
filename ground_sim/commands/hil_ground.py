"""``rlv hil ground`` (the ground station, :mod:`ground_sim.hil.ground`) and ``rlv hil xtce`` (the packet table
as XTCE, :mod:`flight_sw.hil.xtce`): sub-commands of ``rlv hil`` (:mod:`ground_sim.commands.hil`)."""
from __future__ import annotations

import sys

from flight_sw.hil.runtime import DEFAULT_PORTS, LOOPBACK, parse_addr
from ground_sim.errors import positive_float
from ground_sim.hil.ground import DEFAULT_HTTP_PORT

__all__ = ["register", "run_ground_cmd", "run_xtce", "GROUND_HTTP"]

#: default address of the ground station's page (``rlv hil ground --http``, ``rlv hil run --ground-http``)
GROUND_HTTP = f"{LOOPBACK}:{DEFAULT_HTTP_PORT}"


def register(sub, common) -> None:
    """Add ``ground`` and ``xtce`` to the ``rlv hil`` sub-parsers ``sub``; ``common(p)`` adds the shared
    ``--json`` / ``--out`` / ``--ready-file`` options."""
    p = sub.add_parser("ground", help="ground station: receive the FSW node's telemetry, record it, serve a live "
                                      "page on 127.0.0.1, send ground commands")
    p.add_argument("--bind", default=f"{LOOPBACK}:{DEFAULT_PORTS['ground']}",
                   help="UDP address the FSW node sends telemetry to (its --ground) HOST:PORT")
    p.add_argument("--fsw", default=f"{LOOPBACK}:{DEFAULT_PORTS['fsw']}",
                   help="FSW node HOST:PORT (where commands go)")
    p.add_argument("--http", default=GROUND_HTTP,
                   help=f"address of the live page HOST:PORT (default {GROUND_HTTP}; port 0: any)")
    p.add_argument("--timeout", type=positive_float, default=None, help="wall s, whole run (default: until Ctrl-C)")
    p.add_argument("--idle-timeout", type=positive_float, default=None,
                   help="wall s without telemetry (after the first packet) that ends the run")
    common(p)
    p.set_defaults(func=run_ground_cmd)

    p = sub.add_parser("xtce", help="write the packet table as XTCE (the XML that Yamcs and other mission-control "
                                    "tools read)")
    # dest is not "out": the CLI treats args.out as an output folder (created, stamped with a manifest)
    p.add_argument("--out", dest="xtce_file", default=None, metavar="FILE",
                   help="XTCE file to write (default: flight_sw/hil/PACKETS.xtce.xml, next to PACKETS.md)")
    p.set_defaults(func=run_xtce)


def run_ground_cmd(args) -> int:
    from ground_sim.cli import emit
    from ground_sim.hil.ground import GroundConfig, run_ground
    cfg = GroundConfig(bind=parse_addr(args.bind, "--bind"), fsw=parse_addr(args.fsw, "--fsw"),
                       http=parse_addr(args.http, "--http"), timeout_s=args.timeout, idle_timeout_s=args.idle_timeout)

    def ready(url):
        print(f"hil ground: live page {url}  (telemetry on udp {args.bind}, commands to {args.fsw}; Ctrl-C ends)",
              file=sys.stderr, flush=True)
    s = run_ground(cfg, out_dir=args.out, ready_file=args.ready_file, on_ready=ready)
    lk = s["link"]
    human = "\n".join([
        f"hil ground: {s['stop_reason']} after {s['wall_time_s']:.1f} s; {s['telemetry_received']} telemetry packets, "
        f"rejected {lk['rejected_total']}, lost {lk['lost']}",
        f"  commands: {s['commands_sent']} sent, {s['commands_acknowledged']} acknowledged, "
        f"{s['commands_accepted']} accepted",
    ] + ([f"  wrote {args.out}/ground_telemetry.jsonl, ground_commands.jsonl, ground_summary.json"] if args.out else []))
    emit(args, s, human)
    return 0


def run_xtce(args) -> int:
    from flight_sw.hil.xtce import XTCE_FILE, write_xtce
    print(f"wrote {write_xtce(args.xtce_file or XTCE_FILE)}")
    return 0
