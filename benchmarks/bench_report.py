"""Benchmark: ``eavesguard report`` section by section, on the built-in example and a 4-state plant.

Run ``python benchmarks/bench_report.py`` (``--quick``: 200 Monte Carlo paths instead of
the report's default 2,000).  Prints Markdown tables; the results are recorded in
``benchmarks/report.md``.

* Each report is built by :func:`eavesguard.report` into a temporary folder; the
  wall time of each section is ``ReportResult.timings``, and beside it the time
  the progress bar expected (the section's weight,
  :func:`eavesguard.reports.document.timed.section_weight`, in hundredths of a second),
  so the bar's honesty is measured too: the share of the total each section was
  expected to take against the share it took.
* The plants: the built-in paper example (2 states) and ``examples/two_mass.toml``
  (the slow two-mass spring-damper of issue 23, 4 states, ``rho(A) = 0.999``).
* Baseline in the same run: one grid pass of the transient
  (:func:`eavesguard.models.expectations.transient.alarm_stream`, 1,000 steps on the
  default 2,048-cell grid) on the 4-state plant with its products in one piece (as
  before, ``BLAS_ROWS`` = infinity: OpenBLAS splits them over the cores) and in
  512-row blocks (today), median of 3.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import tempfile
import time


def _report(spec, paths: int):
    import eavesguard as eg

    with tempfile.TemporaryDirectory() as d:
        return eg.report(spec, os.path.join(d, "r"), paths=paths)


def _weights(spec, paths: int) -> dict[str, float]:
    from eavesguard.reports.document.build import SECTIONS, ReportOptions
    from eavesguard.reports.document.timed import section_weight

    options = ReportOptions(paths=paths)
    return {name: section_weight(name, spec, options) / 100.0 for name, _ in SECTIONS}


def _pass_times(spec, rows: int) -> list[float]:
    import eavesguard.models.expectations.transient as tr
    from eavesguard.models.expectations.steady import steady_state

    ss, ch, det = steady_state(spec.plant, spec.encoding.noise), spec.channel, spec.detector
    saved, tr.BLAS_ROWS = tr.BLAS_ROWS, rows
    try:
        out = []
        for _ in range(3):
            t = time.perf_counter()
            tr.alarm_stream(ss, gamma=ch.gamma, gamma_bar=ch.gamma_bar, kappa=det.kappa, h=0.5,
                            attack_time=det.attack_time, steps=1000, grid=2048)
            out.append(time.perf_counter() - t)
        return out
    finally:
        tr.BLAS_ROWS = saved


def main() -> None:
    """Run the benchmark and print Markdown tables."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="200 paths instead of 2,000")
    ap.add_argument("--plant", choices=("both", "paper", "two_mass"), default="both",
                    help="one plant only (each run stays within a few minutes under load)")
    args = ap.parse_args()
    import eavesguard as eg

    paths = 200 if args.quick else 2000
    specs = {"built-in example": eg.Spec.from_toml(),
             "two_mass.toml": eg.Spec.from_toml("examples/two_mass.toml")}
    _report(specs["built-in example"], 10)  # compile and cache the kernels first
    if args.plant != "both":
        keep = "built-in example" if args.plant == "paper" else "two_mass.toml"
        specs = {keep: specs[keep]}
    load0 = os.getloadavg()[0]
    runs = {}
    for label, spec in specs.items():
        r = _report(spec, paths)
        runs[label] = (r, _weights(spec, paths))
    two_mass = eg.Spec.from_toml("examples/two_mass.toml")
    slow, fast = _pass_times(two_mass, 10**9), _pass_times(two_mass, 512)
    load1 = os.getloadavg()[0]
    print(f"    machine: {platform.machine()}, {os.cpu_count()} cores, Python "
          f"{platform.python_version()}; load average {load0:.1f} -> {load1:.1f}; "
          f"{paths} paths\n")
    labels = list(runs)
    head = "| section | " + " | ".join(f"{lb}: took (s) | expected (s) | share took / "
                                        "expected" for lb in labels) + " |"
    print(head)
    print("|" + " --- |" * (1 + 3 * len(labels)))
    names = list(runs[labels[0]][0].timings)
    totals = {lb: (sum(runs[lb][0].timings.values()), sum(runs[lb][1].values()))
              for lb in labels}
    for name in names:
        cells = []
        for lb in labels:
            took, expect = runs[lb][0].timings[name], runs[lb][1][name]
            t_all, e_all = totals[lb]
            cells += [f"{took:.2f}", f"{expect:.2f}",
                      f"{100 * took / t_all:.0f} % / {100 * expect / e_all:.0f} %"]
        print(f"| {name} | " + " | ".join(cells) + " |")
    print("| **whole report** | " + " | ".join(
        f"**{runs[lb][0].seconds:.1f}** | {totals[lb][1]:.1f} | " for lb in labels) + " |")
    print("\none transient grid pass, two_mass.toml, 1,000 steps x 2,048 cells (median of 3):")
    print(f"  products in one piece (before): {statistics.median(slow):.2f} s "
          f"{[round(x, 2) for x in slow]}")
    print(f"  512-row blocks (today):         {statistics.median(fast):.2f} s "
          f"{[round(x, 2) for x in fast]}  -> "
          f"{statistics.median(slow) / statistics.median(fast):.1f}x")


if __name__ == "__main__":
    main()
