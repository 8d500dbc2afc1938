"""Cost of the report's figures, the old way and the new way, measured in one run.

The figures are those of ``fdi demo --quick --seed 0`` (the assessment runs once, its
figure requests are collected, then drawn by each variant from the same results).

Baseline ``old``: what the report did before (issue 18): one monitoring figure per
(detector, flight), constrained layout, matplotlib's RGBA PNG at 200 dpi, one figure
after another. The variants change one thing at a time:

- ``fixed``: fixed margins instead of constrained layout (still one figure per flight,
  200 dpi RGBA);
- ``merged``: also one monitoring figure per detector, a panel per flight;
- ``new``: also 150 dpi opaque RGB (:func:`reports.render.figjobs.to_png`): the report's
  default, drawn here (``n_jobs = 1``);
- ``new-jobs2``: the same over two worker processes (pool started before timing, as it
  is after the detectors' stage of ``--jobs 2``).

``pdf old`` / ``pdf new``: :func:`reports.render.pdf.render_pdf` of a document holding
only those figures (the PDF decodes and compresses every image in each layout pass).

With ``--demo``, ``fdi demo --quick --seed 0`` also runs in fresh processes from this
tree and from the baseline revision (``git archive`` of the commit before
``reports/render/figjobs.py`` was added, or ``--baseline-rev``), wall and CPU seconds.
The numerical kernels run on one thread (the toolkit's policy). On a shared machine CPU
seconds are what the code costs and wall seconds what the user waits; the load average
is printed. Usage::

    .venv/bin/python benchmarks/bench_figures.py [--demo] [--jobs 2] [--baseline-rev REV]
"""

from __future__ import annotations

import argparse
import io
import os
import resource
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _collect_jobs():
    """The figure jobs of the quick demo's report, in report order (nothing drawn)."""
    from reports import assess
    from reports.cli.demo import demo_config
    from reports.render import figjobs

    captured: list = []

    def keep(self):  # FigureBatch.run, replaced: keep the jobs, draw nothing
        captured.extend(job for *_, job in self._pending)
        self._pending = []
        return len(captured)

    run, figjobs.FigureBatch.run = figjobs.FigureBatch.run, keep
    try:
        assess(demo_config(quick=True, seed=0))
    finally:
        figjobs.FigureBatch.run = run
    return captured


def _split_timelines(jobs):
    """The old report's jobs: one monitoring figure per (detector, flight)."""
    from reports import figures
    from reports.render.figjobs import FigureJob

    out = []
    for job in jobs:
        if job.plot is not figures.plot_monitoring_timelines:
            out.append(job)
            continue
        (timelines,) = job.args
        titles, onsets = job.kwargs["titles"], job.kwargs["onsets"]
        for tl, title, onset in zip(timelines, titles, onsets):
            out.append(FigureJob(figures.plot_monitoring_timeline, (tl,),
                                 {"title": title, "onset_s": onset}))  # fmt: skip
    return out


def _savefig(job, dpi: float, constrained: bool) -> bytes:
    fig = job.plot(*job.args, **job.kwargs)
    if constrained:
        fig.set_layout_engine("constrained")
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi, metadata={"Software": None})
    return buf.getvalue()


def _timed(fn):
    c0, t0 = time.process_time(), time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t0, time.process_time() - c0


def _pdf_seconds(pngs: list[bytes], dpi: float) -> tuple[float, float, int]:
    from reports.render.document import Document, Figure, Section
    from reports.render.pdf import render_pdf

    s = Section("figures", "Figures")
    for k, png in enumerate(pngs):
        s.add(Figure(png, f"figure {k}", dpi=dpi))
    (data, _pages), wall, cpu = _timed(lambda: render_pdf(Document("figures", "", [s])))
    return wall, cpu, len(data)


def _children_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def _baseline_tree(rev: str | None, folder: Path) -> tuple[str, Path]:
    """The source tree of ``rev`` (default: the parent of the commit adding figjobs.py)."""
    if rev is None:
        added = subprocess.run(
            ["git", "-C", str(ROOT), "log", "--diff-filter=A", "--format=%H", "--",
             "reports/render/figjobs.py"],
            capture_output=True, text=True, check=True,
        ).stdout.split()[-1:]  # fmt: skip
        if not added:
            raise SystemExit("figjobs.py is not committed yet: pass --baseline-rev")
        rev = f"{added[0]}^"
    sha = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", rev],
                         capture_output=True, text=True, check=True).stdout.strip()  # fmt: skip
    tar = subprocess.run(["git", "-C", str(ROOT), "archive", sha], capture_output=True, check=True)
    with tarfile.open(fileobj=io.BytesIO(tar.stdout)) as t:
        t.extractall(folder, filter="data")
    return sha, folder


def _demo(tree: Path, out: Path, jobs: int) -> tuple[float, float, str]:
    """``fdi demo --quick --seed 0`` from ``tree`` in a fresh process: wall, CPU, metrics."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env.update(PYTHONPATH=str(tree), OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1")
    cmd = [sys.executable, "-c", "import sys; from reports.cli.main import main; sys.exit(main())",
           "demo", "--quick", "--seed", "0", "--out", str(out), "--jobs", str(jobs)]  # fmt: skip
    c0, t0 = _children_cpu(), time.perf_counter()
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True, cwd=tree)
    wall, cpu = time.perf_counter() - t0, _children_cpu() - c0
    if proc.returncode != 0:
        raise SystemExit(f"demo from {tree} failed:\n{proc.stderr[-2000:]}")
    # the per-detector metric lines (other text of the summary may change between revisions)
    metrics = "\n".join(ln for ln in proc.stdout.splitlines() if " windows of " in ln)
    return wall, cpu, metrics


def main() -> int:
    """Draw the figures each way and print seconds and ratios to the old path."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--demo", action="store_true", help="also time the whole quick demo")
    parser.add_argument("--jobs", type=int, default=2, help="workers of the parallel variant")
    parser.add_argument("--baseline-rev", default=None, help="git revision of the old demo")
    args = parser.parse_args()
    from flightdata._threads import thread_limits
    from reports.render.figjobs import DPI, draw_all

    load0 = os.getloadavg()
    rows = []
    with thread_limits(torch=True):
        jobs = _collect_jobs()
        old_jobs = _split_timelines(jobs)
        old, w, c = _timed(lambda: [_savefig(j, 200, True) for j in old_jobs])
        rows.append(("old", len(old_jobs), w, c))
        _, w, c = _timed(lambda: [_savefig(j, 200, False) for j in old_jobs])
        rows.append(("fixed", len(old_jobs), w, c))
        _, w, c = _timed(lambda: [_savefig(j, 200, False) for j in jobs])
        rows.append(("merged", len(jobs), w, c))
        new, w, c = _timed(lambda: draw_all(jobs, n_jobs=1))
        rows.append(("new", len(jobs), w, c))
        draw_all(jobs[: 2 * args.jobs], n_jobs=args.jobs)  # start the workers
        par, w, c = _timed(lambda: draw_all(jobs, n_jobs=args.jobs))
        rows.append((f"new-jobs{args.jobs}", len(jobs), w, c))
        same = par == new
        pdf_old = _pdf_seconds(old, 200)
        pdf_new = _pdf_seconds([v for k, v in new if k == "png"], DPI)
    base = rows[0][2]
    print(f"figures of fdi demo --quick --seed 0 (baseline = old: {base:.2f} s wall)")
    print(f"{'variant':<12s} {'figures':>7s} {'wall s':>8s} {'cpu s':>8s} {'s/figure':>9s} "
          f"{'wall/old':>9s}")  # fmt: skip
    for name, n, w, c in rows:
        print(f"{name:<12s} {n:7d} {w:8.2f} {c:8.2f} {w / n:9.3f} {w / base:9.2f}")
    print(f"parallel PNGs identical to serial: {same}")
    for name, (w, c, size) in (("pdf old", pdf_old), ("pdf new", pdf_new)):
        print(f"{name:<12s} {'':7s} {w:8.2f} {c:8.2f} {'':9s} {w / pdf_old[0]:9.2f}"
              f"   {size / 1e6:.1f} MB")  # fmt: skip
    if args.demo:
        with tempfile.TemporaryDirectory() as tmp:
            sha, tree = _baseline_tree(args.baseline_rev, Path(tmp) / "baseline")
            runs = [(f"demo old ({sha}) --jobs 1", tree, 1), ("demo new --jobs 1", ROOT, 1),
                    (f"demo new --jobs {args.jobs}", ROOT, args.jobs)]  # fmt: skip
            got = [(name, *_demo(t, Path(tmp) / f"out{k}", j))
                   for k, (name, t, j) in enumerate(runs)]  # fmt: skip
        print(f"{'whole run':<28s} {'wall s':>8s} {'cpu s':>8s} {'wall/old':>9s}")
        for name, w, c, _m in got:
            print(f"{name:<28s} {w:8.1f} {c:8.1f} {w / got[0][1]:9.2f}")
        same_metrics = all(m == got[0][3] for *_, m in got)
        print(f"printed detector metrics identical to the old demo: {same_metrics}")
    load1 = os.getloadavg()
    print(f"load average (1 / 5 min) before {load0[0]:.1f} / {load0[1]:.1f}, "
          f"after {load1[0]:.1f} / {load1[1]:.1f}")  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
