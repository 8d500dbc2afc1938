"""``fdi watch CONNECTION --model DET.json``: decide a live MAVLink stream window by window."""

from __future__ import annotations

import argparse

__all__ = ["HELP", "EXAMPLE", "add_arguments", "run"]

HELP = "Watch a live MAVLink stream with a saved detector: one line per window, alarm on a fault."
EXAMPLE = """\
fdi watch udpin:0.0.0.0:14550 --model det.json
fdi watch tcp:127.0.0.1:5760 --model det.json --out live.csv
fdi watch /dev/ttyUSB0 --baud 921600 --model det.json --timeout 10
fdi watch udpin:127.0.0.1:14551 --model det.json --max-windows 100   # with fdi replay"""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the ``watch`` arguments to ``parser``.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The sub-command's parser.
    """
    parser.add_argument(
        "connection",
        metavar="CONNECTION",
        help="pymavlink address: udpin:HOST:PORT, tcp:HOST:PORT, or a serial device",
    )
    parser.add_argument(
        "--model",
        required=True,
        metavar="DET.json",
        help="saved detector (fdi monitor --save-detector, or a learned detector's save)",
    )
    parser.add_argument("--out", help="CSV of the decided windows, flushed row by row")
    parser.add_argument("--baud", type=int, default=57600, help="serial baud rate (57600)")
    parser.add_argument(
        "--timeout", type=float, metavar="S", help="stop after S s without a message"
    )
    parser.add_argument("--max-windows", type=int, metavar="N", help="stop after N decisions")
    parser.add_argument(
        "--max-gap",
        type=float,
        metavar="S",
        help="silence of a message type that counts as a gap (default max(0.25 s, 3 samples))",
    )
    parser.add_argument(
        "--all-windows",
        action="store_true",
        help="decide every window, also on the ground and in the 5 s after lift-off",
    )


def run(args: argparse.Namespace) -> int:
    """Run ``fdi watch``; returns 0 when the watch ended by --timeout or --max-windows."""
    import statistics

    from detect import load_detector
    from flightdata.logs._mavlink import open_connection
    from reports.live import watch

    det = load_detector(args.model)
    conn = open_connection(args.connection, baud=args.baud)

    def emit(line: str) -> None:
        print(line, flush=True)

    emit(f"fdi watch: listening on {args.connection}")
    try:
        s = watch(
            conn,
            det,
            emit=emit,
            out=args.out,
            timeout_s=args.timeout,
            max_windows=args.max_windows,
            max_gap_s=args.max_gap,
            gate=None if args.all_windows else "auto",
            keep_rows=False,
        )
    finally:
        conn.close()
    lat = sorted(s.latency_ms)
    text = f"stopped: {s.stopped}; {s.windows} windows decided, {len(s.alarms)} alarm(s)"
    if s.alarms:
        text += f", first at {s.alarms[0]:.3f} s"
    if lat:
        p99 = lat[min(len(lat) - 1, int(0.99 * len(lat)))]
        text += f"; latency median {statistics.median(lat):.2f} ms, p99 {p99:.2f} ms"
    emit(text)
    if args.out:
        emit(f"saved {args.out}")
    return 0
