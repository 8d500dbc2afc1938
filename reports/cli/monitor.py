"""``fdi monitor MODEL.json LOG...``: run a detector window by window over logs.

MODEL is a healthy VARX (``fdi identify``: a statistical detector is built on it from the
options) or a saved detector of any kind (``--save-detector``, ``Detector.save``, ``fdi
assess`` with ``save_detectors``; read with :func:`detect.load_detector`): it is used as
saved, with its own windows and input normalisation, and the options that would build a
detector are refused.

Truth comes from the command line, never from the detector: ``--label`` (or ``--label auto``
/ ``--label-from-filename``: ``m3.bin`` -> ``rotor3``) and ``--onset`` (seconds, or a rule
on the log's events such as ``parm:SERVO*_FUNCTION``, :func:`flightdata.find_onset`). Per
flight it prints the first alarm, the alarms before the onset, the delay after it and
whether the fault was missed (:func:`detect.flight_summary`).
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from .info import add_time_range

__all__ = [
    "HELP",
    "EXAMPLE",
    "ALIASES",
    "add_arguments",
    "run",
    "build_detector",
    "choices",
    "summary_path",
    "with_truth",
    "BUILD_OPTIONS",
    "saved_detector_options",
]

HELP = (
    "Monitor flight logs with a residual test of a saved healthy VARX, or with a saved "
    "detector (learned ones too), one decision per window; first alarm, pre-onset alarms "
    "and delay per flight."
)
EXAMPLE = """\
fdi monitor healthy.json ../shared/data/ardupilot-quad-props/hover/cut20mm_1.bin --window 2
fdi monitor healthy.json flight.bin --detector sprt --alpha 0.01 --beta 0.05 --out timeline.csv
fdi monitor healthy.json flight.bin --calibrate good_1.bin good_2.bin   # empirical threshold
fdi monitor sitl.json ../shared/data/ardupilot-sitl-motor/hexa-plus/m3.bin --whole \\
    --onset parm:SERVO*_FUNCTION --label auto --out m3.csv   # also writes m3_flights.csv
fdi monitor healthy.json flight.bin --calibrate good_1.bin --save-detector det.json
fdi monitor det.json new_1.bin new_2.bin --out new.csv   # a saved detector (TSNN too)"""

#: Options that build a detector from a VARX file, with their defaults (None on the
#: command line, so a saved detector can refuse what was given).
BUILD_OPTIONS = {
    "detector": "chi2",
    "alpha": 0.05,
    "beta": 0.05,
    "k": 2.0,
    "arl0": 1000.0,
    "window": 1.0,
    "step": 1.0,
}

#: Older spellings ``--detector`` still accepts, and the registry name each stands for.
ALIASES = {"chi2-mean": "chi2_mean"}


def choices() -> list[str]:
    """``--detector`` names: the statistical detectors of :mod:`detect.registry`, sorted,
    and the :data:`ALIASES`."""
    from detect import registry

    names = [n for n, e in registry.DETECTORS.items() if e.kind == "statistical"]
    return sorted([*names, *ALIASES])


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the ``monitor`` arguments to ``parser``.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The sub-command's parser.
    """
    parser.add_argument(
        "model",
        metavar="MODEL",
        help="healthy model file (fdi identify), or a saved detector (--save-detector, "
        "Detector.save, fdi assess save_detectors): then used as saved",
    )
    parser.add_argument("logs", nargs="+", metavar="LOG", help="flight log(s) to monitor")
    parser.add_argument(
        "--detector",
        choices=choices(),
        help="statistical detector of detect.registry (default chi2: normalised "
        "innovations squared per window)",
    )
    parser.add_argument("--alpha", type=float, help="false-alarm level (0.05)")
    parser.add_argument("--beta", type=float, help="SPRT missed-fault level (0.05)")
    parser.add_argument("--k", type=float, help="SPRT/CUSUM covariance inflation under H1 (2.0)")
    parser.add_argument("--arl0", type=float, help="CUSUM in-control run length, samples (1000)")
    parser.add_argument(
        "--window", type=float, help="window length, s (1.0; a saved detector's own)"
    )
    parser.add_argument("--step", type=float, help="window step, s (1.0; a saved detector's own)")
    parser.add_argument(
        "--calibrate",
        nargs="+",
        metavar="HEALTHY_LOG",
        help="healthy logs: use the empirical 1 - alpha threshold on their windows (airborne "
        "part, or whole with --whole; --start/--end apply to LOG only)",
    )
    parser.add_argument(
        "--label",
        help="ground-truth label of every LOG (e.g. healthy, cut20mm); 'auto': the motor the "
        "onset rule names, else the file name's (m3.bin -> rotor3)",
    )
    parser.add_argument(
        "--label-from-filename",
        action="store_true",
        help="the same as --label auto",
    )
    parser.add_argument(
        "--onset",
        metavar="SECONDS|RULE",
        help="fault onset: seconds on the log clock, or KIND:PATTERN matched against the "
        "log's events (parm:SERVO*_FUNCTION, msg:Potential*, ev:..., mode:...); windows "
        "ending before it are healthy in the truth",
    )
    parser.add_argument("--whole", action="store_true", help="no airborne trimming")
    add_time_range(parser, what="monitor")
    parser.add_argument(
        "--normalise",
        action="store_true",
        help="inputs on 0..1 from their actuator ranges (for a model fitted with --normalise; "
        "a saved detector follows what it was trained on)",
    )
    parser.add_argument(
        "--out",
        help="write the timeline as CSV (atomically; with several LOGs a first column "
        "'flight'), and the per-flight summary beside it as OUT_flights.csv",
    )
    parser.add_argument("--rows", action="store_true", help="print every window's row")
    parser.add_argument(
        "--save-detector",
        metavar="DET.json",
        help="save the fitted detector (its threshold and model) for fdi watch / fdi scan",
    )


def build_detector(name: str, model: Any, args: argparse.Namespace, empirical: bool) -> Any:
    """The detector ``--detector NAME`` stands for, unfitted.

    The options the detector's constructor has (``--alpha``, ``--beta``, ``--k``,
    ``--arl0``, ``--window``, ``--step``) are passed to it; the others do not apply.

    Parameters
    ----------
    name : str
        A statistical name of :data:`detect.registry.DETECTORS` or an :data:`ALIASES` key.
    model : sysid.VARX
        The healthy model.
    args : argparse.Namespace
        Parsed options (``alpha``, ``beta``, ``k``, ``arl0``, ``window``, ``step``).
    empirical : bool
        Use ``threshold="empirical"``.

    Raises
    ------
    ConfigError
        If ``name`` is not a statistical detector of the registry.
    """
    import inspect

    from detect import registry
    from flightdata import ConfigError

    entry = registry.get(ALIASES.get(name, name))
    if entry.kind != "statistical":
        raise ConfigError(f"--detector must be one of {choices()}, got {name!r}")
    options = {
        "alpha": args.alpha,
        "beta": args.beta,
        "k": args.k,
        "arl0": args.arl0,
        "threshold": "empirical" if empirical else "theoretical",
        "window_s": args.window,
        "step_s": args.step,
    }
    accepted = inspect.signature(entry.cls.__init__).parameters
    params = {k: v for k, v in options.items() if k in accepted and k not in entry.fixed}
    return entry.build(model, **params)


def _match_channels(flight: Any, model: Any) -> Any:
    """Select the model's channels from the flight when it has them by name."""
    names = set(flight.y_names) | set(flight.u_names)
    if set(model.y_names_) | set(model.u_names_) <= names and (
        flight.y_names != model.y_names_ or flight.u_names != model.u_names_
    ):
        return flight.select(y=model.y_names_, u=model.u_names_)
    return flight


def with_truth(flight: Any, path: str, label: str | None, onset: str | None) -> Any:
    """The flight with the truth the options state (``--label``, ``--onset``).

    Parameters
    ----------
    flight : Flight
        As read, with its events.
    path : str
        Its log file (for ``--label auto``).
    label : str or None
        ``"auto"``: ``rotor<k>`` for the first motor the onset rule names, else the one the
        file name names (:func:`flightdata.label_from_filename`); another string sets that
        label; None keeps the flight's.
    onset : str or None
        Seconds or a ``KIND:PATTERN`` rule (:func:`flightdata.find_onset`).

    Raises
    ------
    ConfigError
        ``auto`` when neither the onset rule nor the file name names a motor.
    FlightDataError
        The rule matches no event (the message lists the log's names of that kind).
    """
    from flightdata import ConfigError, label_from_filename

    if onset is not None:
        flight = flight.with_onset(onset, label=None if label == "auto" else label)
    elif label not in (None, "auto"):
        flight = flight.replace(label=label)
    if label == "auto":
        by_rule = "fault_rotor_onsets_s" in flight.meta  # the rule's events named motors
        found = f"rotor{flight.meta['fault_rotors'][0]}" if by_rule else label_from_filename(path)
        if found is None:
            raise ConfigError(
                f"--label auto: the file name of {flight.name!r} names no motor (m3.bin, "
                f"m1m2.bin) and the onset rule {onset!r} names none; pass --label LABEL"
            )
        flight = flight.replace(label=found)
    return flight


def summary_path(out: str | Path) -> Path:
    """Where ``--out OUT`` writes the per-flight summary: ``OUT_flights.csv`` beside it."""
    out = Path(out)
    return out.with_name(out.stem + "_flights.csv")


def _read(paths: list[str], args: argparse.Namespace, fs: float | None, ranged: bool) -> list:
    """Logs as the options say; ``--start``/``--end`` apply to the monitored logs only
    (``ranged``), calibration logs keep the airborne trimming (or ``--whole``)."""
    from .identify import load_flights
    from .info import time_range

    return load_flights(
        paths,
        fs=fs,
        airborne=not args.whole,
        time_range=time_range(args) if ranged else None,
        normalise=args.normalise,
    )


def _print_outcome(flight: Any, row: dict[str, Any]) -> None:
    """The onset lines of one flight (nothing when its onset is unknown)."""
    onset = flight.meta.get("fault_onset_s")
    if onset is None:
        return
    event = flight.meta.get("fault_onset_event") or ""
    said = f" ({flight.meta.get('fault_onset_rule', '')}: {event})" if event else ""
    print(f"  onset       {onset:.3f} s{said}, truth {flight.label or 'unknown'}")
    if not flight.t[0] <= onset <= flight.t[-1]:
        print(
            f"  note        the onset lies outside the monitored span "
            f"{flight.t[0]:.3f}..{flight.t[-1]:.3f} s (use --whole or --start/--end)"
        )
    before = f"{row['alarms_before_onset']} alarm(s) before the onset"
    if row["missed"]:
        print(f"  delay       missed: no alarm after the onset; {before}")
    else:
        first = onset + row["delay_s"]
        print(
            f"  delay       {row['delay_s']:.3f} s (first alarm after the onset at "
            f"{first:.3f} s); {before}"
        )


def _schema(path: str) -> str | None:
    """The ``schema`` of a JSON file (None when it is not one)."""
    import json

    try:
        return json.loads(Path(path).read_text(encoding="utf-8")).get("schema")
    except (OSError, UnicodeDecodeError, ValueError, AttributeError):
        return None


def _is_saved_detector(path: str) -> bool:
    """Whether ``path`` is a saved detector (by its schema), not a healthy model."""
    from detect._persist import _LEARNED, SCHEMA

    return _schema(path) in {SCHEMA, *_LEARNED}


def saved_detector_options(det: Any, args: argparse.Namespace) -> dict[str, Any]:
    """Check the options against a saved detector and return its channels and windows.

    Parameters
    ----------
    det : Detector
        Fitted, from :func:`detect.load_detector`.
    args : argparse.Namespace
        Parsed ``fdi monitor`` options.

    Returns
    -------
    dict
        :func:`detect._persist.detector_channels` of ``det`` and ``normalise`` (whether its
        healthy model was fitted on normalised inputs; ``--normalise`` or that).

    Raises
    ------
    ConfigError
        An option that builds a detector was given (``--detector``, ``--alpha``, ``--beta``,
        ``--k``, ``--arl0``, ``--calibrate``, ``--save-detector``), or ``--window`` /
        ``--step`` differ from the detector's own.

    Notes
    -----
    Choice: ``--normalise`` is implied by a detector whose model records normalised inputs;
    passed for one that does not, the flights are normalised and the detector's own check
    refuses them (one line), as for a VARX file.
    """
    from detect._persist import detector_channels
    from flightdata import ConfigError

    ch = detector_channels(det)
    name = type(det).__name__
    for opt in ("detector", "alpha", "beta", "k", "arl0", "calibrate", "save_detector"):
        if getattr(args, opt, None) is not None:
            flag = "--" + opt.replace("_", "-")
            raise ConfigError(
                f"{flag} builds a detector, but MODEL {args.model!r} is a saved {name}: "
                f"drop {flag} (it decides as saved) or pass a healthy VARX file"
            )
    for opt, key in (("window", "window_s"), ("step", "step_s")):
        given = getattr(args, opt, None)
        if given is not None and abs(given - ch[key]) > 1e-9 * max(1.0, ch[key]):
            raise ConfigError(
                f"--{opt} {given:g} differs from the saved {name}'s {key}={ch[key]:g} s: "
                f"drop --{opt} (a saved detector decides on its own windows)"
            )
    model = getattr(det, "model_", None)
    rec = getattr(model, "fitted_on_", None) or {}
    ch["normalise"] = bool(args.normalise or rec.get("inputs_normalised"))
    return ch


def _select(flight: Any, y_names: list[str], u_names: list[str]) -> Any:
    """Select the given channels from the flight when it has them by name."""
    names = set(flight.y_names) | set(flight.u_names)
    if set(y_names) | set(u_names) <= names and (
        flight.y_names != y_names or flight.u_names != u_names
    ):
        return flight.select(y=y_names, u=u_names)
    return flight


def run(args: argparse.Namespace) -> int:
    """Run ``fdi monitor``; returns 0 when the logs were monitored."""
    import math

    import pandas as pd

    from detect import flight_summary, load_detector, monitor
    from detect.metrics import evaluate
    from flightdata import ConfigError
    from sysid import VARX

    label = "auto" if args.label_from_filename else args.label
    if args.label_from_filename and args.label not in (None, "auto"):
        raise ConfigError(
            f"--label-from-filename and --label {args.label!r} disagree; pass one of them"
        )
    calib = []
    if _is_saved_detector(args.model):
        det = load_detector(args.model)
        ch = saved_detector_options(det, args)
        args.normalise = ch["normalise"]
        window, step = ch["window_s"], ch["step_s"]
        fs = ch["fs"] if math.isfinite(ch["fs"]) else None
        flights = _read(args.logs, args, fs, True)
        flights = [
            with_truth(_select(f, ch["y_names"], ch["u_names"]), p, label, args.onset)
            for f, p in zip(flights, args.logs)
        ]
    else:
        for opt, default in BUILD_OPTIONS.items():
            if getattr(args, opt, None) is None:
                setattr(args, opt, default)
        window, step = args.window, args.step
        model = VARX.load(args.model)
        fs = None if math.isnan(model.fs_) else model.fs_
        flights = _read(args.logs, args, fs, True)
        flights = [
            with_truth(_match_channels(f, model), p, label, args.onset)
            for f, p in zip(flights, args.logs)
        ]
        if args.calibrate:
            calib = [
                _match_channels(f, model).replace(label="healthy")
                for f in _read(args.calibrate, args, fs or flights[0].fs, False)
            ]
        det = build_detector(args.detector, model, args, empirical=bool(calib)).fit(calib)
        if args.save_detector:
            print(f"saved detector {det.save(args.save_detector)}")
    timelines = []
    for flight in flights:
        tl = monitor(det, flight, window_s=window, step_s=step)
        timelines.append(tl)
        n = len(tl)
        k = int((tl.decision != "healthy").sum())
        kind = getattr(det, "threshold_kind_", None)
        print(f"{flight.name}: {n} windows of {window:g} s every {step:g} s, {det!r}")
        if kind is not None:
            source = f" from {len(calib)} healthy log(s)" if calib else ""
            print(f"  threshold   {kind}{source}")
        else:
            print(f"  detector    saved {type(det).__name__} from {args.model}")
        print(f"  fault       {k} of {n} windows ({100.0 * k / n:.1f} %)")
        if k:
            first = tl[tl.decision != "healthy"].iloc[0]
            said = "" if first.decision == "fault" else f" ({first.decision})"
            print(f"  first alarm window {first.t_start:.3f}..{first.t_end:.3f} s{said}")
        _print_outcome(flight, tl.attrs["flight_summary"])
        print(
            f"  decision    {1e3 * tl.seconds.mean():.4f} ms per window in one batch, "
            f"{1e3 * tl.attrs['latency_s']:.4f} ms for a window alone (live)"
        )
        if flight.label is not None:
            print(evaluate(tl).summary())
        if args.rows:
            print(tl.to_string(index=False))
    onsets = {f.name: f.meta.get("fault_onset_s") for f in flights}
    if len(flights) == 1:
        table, summary = timelines[0], flight_summary(timelines[0])
    else:
        table = pd.concat(
            [tl.assign(flight=f.name) for f, tl in zip(flights, timelines)], ignore_index=True
        )
        table = table[["flight", *timelines[0].columns]]
        summary = flight_summary(table, onsets)
        print("per flight:")
        print(summary.to_string(index=False))
    if args.out:
        from flightdata._atomic import atomic_write

        out = atomic_write(Path(args.out), table.to_csv(index=False))
        side = atomic_write(summary_path(out), summary.to_csv(index=False))
        print(f"saved {out} (timeline) and {side} (per flight)")
    return 0
