"""``fdi replay LOG --to udpout:HOST:PORT``: send a DataFlash log as a MAVLink stream."""

from __future__ import annotations

import argparse

__all__ = ["HELP", "EXAMPLE", "add_arguments", "run", "parse_speed"]

HELP = "Send a DataFlash log as a live MAVLink stream (ATTITUDE, RAW_IMU, SERVO_OUTPUT_RAW)."
EXAMPLE = """\
fdi replay ../shared/data/ardupilot-sitl-motor/hexa-plus/m3.bin --to udpout:127.0.0.1:14551
fdi replay flight.bin --to udpout:127.0.0.1:14551 --speed 10
fdi replay flight.bin --to tcpin:0.0.0.0:5760 --speed max --messages ATTITUDE SERVO_OUTPUT_RAW"""


def parse_speed(text: str) -> float:
    """``--speed``: a positive number (log seconds per wall second) or ``max``."""
    if text.strip().lower() == "max":
        return float("inf")
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"--speed must be a number or 'max', got {text!r}"
        ) from None
    if not v > 0 or v == float("inf"):
        raise argparse.ArgumentTypeError(f"--speed must be > 0 (or 'max'), got {text!r}")
    return v


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the ``replay`` arguments to ``parser``.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The sub-command's parser.
    """
    parser.add_argument("log", metavar="LOG", help="ArduPilot DataFlash .bin log")
    parser.add_argument(
        "--to", required=True, metavar="ADDRESS", help="pymavlink address, e.g. udpout:HOST:PORT"
    )
    parser.add_argument(
        "--speed",
        type=parse_speed,
        default=1.0,
        help="log seconds per wall second: 1 (real time, default), N, or max",
    )
    parser.add_argument(
        "--messages",
        nargs="+",
        choices=["ATTITUDE", "RAW_IMU", "SERVO_OUTPUT_RAW"],
        help="which messages to send (default all the log gives; HEARTBEAT always)",
    )


def run(args: argparse.Namespace) -> int:
    """Run ``fdi replay``; returns 0 when every message was sent."""
    from flightdata.logs._mavlink import replay

    speed = "max" if args.speed == float("inf") else f"{args.speed:g}x"
    print(f"fdi replay: {args.log} -> {args.to} at {speed}", flush=True)
    r = replay(args.log, args.to, speed=args.speed, messages=args.messages)
    counts = ", ".join(f"{k} {v}" for k, v in sorted(r["counts"].items()))
    print(
        f"sent {r['messages']} messages ({counts}) covering {r['log_s']:.1f} s of log in "
        f"{r['wall_s']:.2f} s",
        flush=True,
    )
    return 0
