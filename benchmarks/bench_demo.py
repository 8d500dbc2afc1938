"""Time each stage of ``fdi demo --quick`` and print its share of the whole run.

Baseline: the whole run (assessment + HTML + PDF + JSON), measured in this same run, so
the slowest stage is obvious whatever the machine. BLAS/OpenMP and torch run on one
thread (``flightdata._threads.thread_limits``, the policy of ``fdi``); ``--jobs N`` runs
the folds and detectors over N worker processes (their stages then sum the workers'
times, so shares above 100 % of wall time are possible). Usage::

    .venv/bin/python benchmarks/bench_demo.py [--full] [--seed N] [--jobs N]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path


def main() -> int:
    """Run the quick demo once and print seconds and share per stage."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--full", action="store_true", help="time the full demo instead")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--jobs", type=int, default=1, help="worker processes (n_jobs)")
    args = parser.parse_args()
    from flightdata._threads import thread_limits
    from reports import assess
    from reports.cli.demo import demo_config

    with thread_limits(torch=True):
        t0 = time.perf_counter()
        result = assess(demo_config(quick=not args.full, seed=args.seed), n_jobs=args.jobs)
        t_assess = time.perf_counter() - t0
    stages = dict(result.timing)
    for name, render in (
        ("render: html", result.render_html),
        ("render: pdf", result.render_pdf),
        ("render: json", lambda: result.to_dict()),
    ):
        t1 = time.perf_counter()
        render()
        stages[name] = time.perf_counter() - t1
    with tempfile.TemporaryDirectory() as tmp:
        t1 = time.perf_counter()
        result.write(Path(tmp))
        stages["write (render all + atomic writes)"] = time.perf_counter() - t1
    total = t_assess + stages["write (render all + atomic writes)"]
    accounted = sum(v for k, v in result.timing.items())
    stages["other (imports, simulation setup, bookkeeping)"] = max(0.0, t_assess - accounted)
    mode = "full" if args.full else "quick"
    print(f"fdi demo --{mode}: {total:.2f} s in total (baseline = 1.00)")
    print(f"{'stage':<52s} {'seconds':>9s} {'share':>7s}")
    for name, sec in sorted(stages.items(), key=lambda kv: -kv[1]):
        if name.startswith("render:"):
            continue
        print(f"{name:<52s} {sec:9.3f} {sec / total:7.1%}")
    print("renderers alone (also inside 'write'):")
    for name in ("render: html", "render: pdf", "render: json"):
        print(f"  {name:<50s} {stages[name]:9.3f} {stages[name] / total:7.1%}")
    budget = 300.0 if args.full else 90.0
    print(f"budget {budget:.0f} s: {total / budget:.2f} of it used")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
