"""Wall time of ``fdi assess docs/examples/assess_real.toml`` and ``fdi demo --quick``, at
idle and beside a CPU-bound process, as ratios measured in one run (issue 18 targets).

Baseline: the real-log assessment with the defaults (one thread per process, no worker),
measured first in this same run. Every run is the ``fdi`` command in a fresh process, so
imports and start-up count. The variants:

- ``busy``: the same run while a busy-loop process (started and stopped here) takes a
  core: target <= 1.3x the baseline (issue 18 measured 768 s vs 21-50 s when
  oversubscribed BLAS pools met other load);
- ``jobs2``: ``--jobs 2`` (folds and detectors over two worker processes);
- ``threads2``: ``FDI_THREADS=2``, the pools as NumPy starts them on this 2-core machine
  (the old behaviour);
- ``demo``: ``fdi demo --quick`` at idle: target <= 45 s.

Each line gives wall and CPU seconds (the children's user + system time: on a shared
machine CPU time is what the code costs, wall time what the user waits). The load average
is printed before and after: with other processes running, "idle" means "without our busy
loop", and the ratios are only as clean as the load was steady. Usage::

    .venv/bin/python benchmarks/bench_assess.py [--repeat 1] [--only base,busy,demo]

The logs come from ``$FDI_SHARED_DATA`` (default ``../shared/data`` beside the repository);
the configuration is copied to a temporary folder with its globs made absolute.
"""

from __future__ import annotations

import argparse
import os
import re
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "docs" / "examples" / "assess_real.toml"
VARIANTS = ("base", "busy", "jobs2", "threads2", "demo")
TARGETS = {"base": ("s", 60.0), "busy": ("x", 1.3), "demo": ("s", 45.0)}


def _data() -> Path:
    env = os.environ.get("FDI_SHARED_DATA")
    for p in ([Path(env)] if env else []) + [ROOT.parent / "shared" / "data"]:
        if p.is_dir():
            return p.resolve()
    raise SystemExit("no shared data: set FDI_SHARED_DATA to the folder of the flight logs")


def _config(folder: Path) -> Path:
    """assess_real.toml with its ``.../shared/data/`` globs pointing at the data folder."""
    text = CONFIG.read_text(encoding="utf-8")
    data = _data().as_posix()
    text = re.sub(r'glob = "(?:\.\./)+shared/data/', f'glob = "{data}/', text)
    out = folder / "assess_real.toml"
    out.write_text(text, encoding="utf-8")
    return out


def _children_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def _fdi(args: list[str], env: dict[str, str]) -> tuple[float, float]:
    """Run ``fdi ARGS`` in a fresh process; returns (wall s, CPU s)."""
    cmd = [sys.executable, "-c", "import sys; from reports.cli.main import main; sys.exit(main())"]
    cpu0, t0 = _children_cpu(), time.perf_counter()
    proc = subprocess.run([*cmd, *args], env=env, capture_output=True, text=True)
    wall, cpu = time.perf_counter() - t0, _children_cpu() - cpu0
    if proc.returncode != 0:
        raise SystemExit(f"fdi {' '.join(args)} failed:\n{proc.stderr[-2000:]}")
    return wall, cpu


def main() -> int:
    """Run the variants and print wall/CPU seconds and ratios to the baseline."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=1, help="runs per variant (best kept)")
    parser.add_argument("--only", default=",".join(VARIANTS), help="comma-separated variants")
    args = parser.parse_args()
    only = [v for v in args.only.split(",") if v]
    unknown = sorted(set(only) - set(VARIANTS))
    if unknown:
        raise SystemExit(f"unknown variants {unknown}; choose from {list(VARIANTS)}")
    env = {k: v for k, v in os.environ.items() if not k.endswith("_NUM_THREADS")}
    env.pop("FDI_THREADS", None)
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    load0 = os.getloadavg()
    results: dict[str, tuple[float, float]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        cfg = str(_config(Path(tmp)))
        for name in only:
            best = (float("inf"), float("inf"))
            for k in range(args.repeat):
                out = str(Path(tmp) / f"{name}-{k}")
                run_env, argv = dict(env), ["assess", cfg, "--out", out, "--quiet"]
                if name == "jobs2":
                    argv += ["--jobs", "2"]
                elif name == "threads2":
                    run_env["FDI_THREADS"] = "2"
                elif name == "demo":
                    argv = ["demo", "--quick", "--out", out, "--quiet"]
                busy = None
                if name == "busy":
                    busy = subprocess.Popen([sys.executable, "-c", "while True: pass"])
                try:
                    got = _fdi(argv, run_env)
                finally:
                    if busy is not None:
                        busy.kill()
                        busy.wait()
                best = min(best, got)
            results[name] = best
            print(f"  {name:<9s} wall {best[0]:7.1f} s  cpu {best[1]:7.1f} s", flush=True)
    load1 = os.getloadavg()
    print(
        f"load average (1 / 5 min) before {load0[0]:.1f} / {load0[1]:.1f}, "
        f"after {load1[0]:.1f} / {load1[1]:.1f}"
    )
    base = results.get("base")
    print(f"{'variant':<10s} {'wall s':>8s} {'cpu s':>8s} {'wall/base':>10s}  target")
    for name, (wall, cpu) in results.items():
        ratio = f"{wall / base[0]:10.2f}" if base else f"{'-':>10s}"
        unit, limit = TARGETS.get(name, ("", None))
        if limit is None:
            target = ""
        elif unit == "x":
            met = base and wall / base[0] <= limit
            target = f"<= {limit}x base: {'met' if met else 'NOT met'}"
        else:
            target = f"<= {limit:.0f} s: {'met' if wall <= limit else 'NOT met'}"
        print(f"{name:<10s} {wall:8.1f} {cpu:8.1f} {ratio}  {target}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
