"""Timing of ``stzgran paper``: the whole default command must take under 30 s wall.

Prints, each as the median of a few runs in fresh interpreters:

* the whole default command ``python -m stzgran paper --out <tmp>`` (goal: < 30 s wall)
  and the reduced ``--quick`` run the tests use, with their CPU time (user + sys of the
  child), so that a slow wall time on a shared machine can be told from a slow program;
* a baseline measured in the same run: a fresh interpreter that only imports numpy,
  scipy, pandas and matplotlib (pyplot, Agg) and saves one empty figure — the floor any
  command that writes PNGs pays — and the ratio of the command to it;
* from the full run's paper.json: the compute time of each statement.

Run from the repository root: ``python benchmarks/paper_timing.py``.
"""

import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

#: Fresh-interpreter repeats of each command (the full one takes ~5–15 s).
RUNS = 3
GOAL_S = 30.0

BASELINE = ("import numpy, scipy.integrate, scipy.optimize, pandas, matplotlib; "
            "matplotlib.use('Agg'); import matplotlib.pyplot as plt; "
            "import sys; fig = plt.figure(); fig.savefig(sys.argv[1])")


def timed(cmd):
    """Wall time and child CPU time (user + sys) of one subprocess run."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run(cmd, cwd=ROOT, check=True, capture_output=True)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu


def median_of(cmd, runs=RUNS):
    walls, cpus = zip(*(timed(cmd) for _ in range(runs)))
    return statistics.median(walls), statistics.median(cpus)


def main():
    with tempfile.TemporaryDirectory() as tmp:
        png = os.path.join(tmp, "empty.png")
        base_wall, base_cpu = median_of([sys.executable, "-c", BASELINE, png])
        full_out = os.path.join(tmp, "full")
        full_wall, full_cpu = median_of([sys.executable, "-m", "stzgran", "paper", "--quiet",
                                         "--out", full_out])
        quick_wall, quick_cpu = median_of([sys.executable, "-m", "stzgran", "paper",
                                           "--quick", "--quiet", "--out",
                                           os.path.join(tmp, "quick")])
        meta = json.loads(Path(full_out, "paper.json").read_text())
    model = next((line.split(":", 1)[1].strip() for line in
                  Path("/proc/cpuinfo").read_text().splitlines()
                  if line.startswith("model name")), "unknown CPU") \
        if Path("/proc/cpuinfo").exists() else "unknown CPU"
    print(f"machine: {model}, {os.cpu_count()} CPUs, load average "
          f"{', '.join(f'{x:.2f}' for x in os.getloadavg())}")
    print(f"baseline (imports + one empty PNG): wall {base_wall:.2f} s, cpu {base_cpu:.2f} s")
    print(f"stzgran paper (full):   wall {full_wall:.2f} s, cpu {full_cpu:.2f} s, "
          f"{full_wall / base_wall:.1f}× baseline wall; goal < {GOAL_S:g} s: "
          f"{'met' if full_wall < GOAL_S else 'NOT met'}")
    print(f"stzgran paper --quick:  wall {quick_wall:.2f} s, cpu {quick_cpu:.2f} s, "
          f"{quick_wall / base_wall:.1f}× baseline wall")
    print(f"full run, compute only (paper.json): {meta['wall_time_s']:.2f} s")
    for st in meta["results"]["statements"]:
        print(f"  {st['key']:<20} {st['wall_time_s']:.3f} s  {st['verdict']}")


if __name__ == "__main__":
    main()
