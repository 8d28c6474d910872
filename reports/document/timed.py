"""Run the sections of a report one by one, timing each and reporting weighted progress.

A report's bar is honest when its total is known before the first section
runs and each section advances it by its expected cost: :func:`run_sections`
takes the sections with their weights (in seconds of a typical run, from
``benchmarks/report.md``), calls ``progress(done, total, name)`` as each
section starts, so that the bar names the section at work, and once more at
the end, and returns the wall time of each section (``ReportResult.timings``).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from typing import Any

#: Seconds of the sections of ``eavesguard report`` that cost little or a fixed amount
#: (the built-in example on a quiet 2-core machine, ``benchmarks/report.md``).
SECTION_SECONDS = {"spec": 0.01, "steady_state": 0.01, "design": 0.6, "curves": 0.3,
                   "relative": 0.15, "jammer": 0.05, "limits": 0.01, "reproducibility": 0.01}
#: Seconds per unit of work of the sections that scale (fitted on the two plants of
#: ``benchmarks/report.md``): sampled path-steps of the detector, closed-loop path-steps of a
#: 2-state plant, transient cell-steps (steps x grid x (n^2 + 4): the moments moved per cell,
#: the mass and a step's overhead), attack path-steps of a 2-state plant, and the fixed part
#: of the transient (its figures).
DETECTION_RATE, CLOSED_LOOP_RATE, CLOSED_LOOP_FIXED = 8.6e-8, 1.6e-7, 1.0
TRANSIENT_RATE, TRANSIENT_FIXED, ATTACK_RATE = 5.1e-7, 3.0, 5.9e-6

__all__ = ["run_sections", "section_weight", "bursty_weight", "unstable_weight",
           "SECTION_SECONDS"]


def run_sections(sections: Sequence[tuple[str, int, Callable[[], Any]]],
                 progress: Callable[..., None] | None) -> dict[str, float]:
    """Run ``(name, weight, run)`` in order; the seconds each took, by name.

    Parameters
    ----------
    sections : sequence of (str, int, callable)
        The section's name (shown on the bar), its weight (expected cost, > 0)
        and what runs it.
    progress : callable, optional
        ``progress(done, total, name)``: ``done`` the weights of the sections
        finished, ``total`` their sum (the same at every call), ``name`` the
        section starting (``None`` at the end, when ``done == total``).

    Returns
    -------
    dict of str to float
        Wall seconds of each section, in order.
    """
    total = sum(w for _, w, _ in sections)
    done, timings = 0, {}
    for name, weight, run in sections:
        if progress is not None:
            progress(done, total, name)
        start = time.perf_counter()
        run()
        timings[name] = time.perf_counter() - start
        done += weight
    if progress is not None:
        progress(total, total, None)
    return timings


def _iid_single(spec: Any) -> bool:
    """Whether the attack and transient sections run (one plant, i.i.d. channels, no ``W``)."""
    from eavesguard.models.base.errors import SpecError

    if spec.multi_plant or spec.plant.W is not None:
        return False
    try:
        spec.channel.require_iid("the report")
    except SpecError:
        return False
    return True


def _plant_size(spec: Any) -> int:
    return max(p.A.shape[0] for p in spec.plants)


def _detection(spec: Any, options: Any) -> float:
    det = spec.detector
    if det is None:
        return 0.0
    tpaths = options.threshold_paths or det.paths
    return DETECTION_RATE * (options.paths * det.horizon + tpaths * det.attack_time)


def _closed_loop(spec: Any, options: Any) -> float:
    attack = spec.detector.attack_time if spec.detector is not None else 0
    n = _plant_size(spec)
    steps = options.paths * (attack + options.after_attack + 600) + 200 * (attack + 300)
    return CLOSED_LOOP_FIXED + CLOSED_LOOP_RATE * steps * (n * n + 4) / 8.0


def _transient(spec: Any, options: Any) -> float:
    det = spec.detector
    if det is None or det.pfa is None or not _iid_single(spec):
        return 0.0
    n2 = _plant_size(spec) ** 2
    steps = det.attack_time + spec.design.window
    return TRANSIENT_FIXED + TRANSIENT_RATE * steps * options.transient_grid * (n2 + 4)


def _attack(spec: Any, options: Any) -> float:
    if not _iid_single(spec):
        return 0.0
    n = _plant_size(spec)
    # the table (3 encodings x 160 steps) and the 12 runs against mu (100 steps, <= 1000 paths)
    work = options.paths * 160 * 3 + min(options.paths, 1000) * 100 * 12
    return ATTACK_RATE * work * (n * n + 2) / 6.0  # the decoy filter grows faster than n^2


_SCALING = {"detection": _detection, "closed_loop": _closed_loop, "transient": _transient,
            "attack": _attack}


def section_weight(name: str, spec: Any, options: Any) -> int:
    """Expected cost of a section of ``eavesguard report``, in hundredths of a second (>= 1).

    Parameters
    ----------
    name : str
        The section's key in ``data.json``.
    spec : Spec
    options : ReportOptions
        Its sizes (paths, threshold paths, transient grid).

    Returns
    -------
    int
        The weight of the section on the report's bar.
    """
    fn = _SCALING.get(name)
    seconds = fn(spec, options) if fn is not None else SECTION_SECONDS.get(name, 0.1)
    return max(1, round(100.0 * seconds))


#: Seconds of the sections of the bursty-channel report (examples/bursty.toml, measured
#: under load: only their ratios matter), with the Monte Carlo parts per path-step:
#: detection per threshold path and pre-change step, closed loop per path and step.
BURSTY_SECONDS = {"channels": 0.01, "steady_state": 0.4, "design": 3.0, "bursts": 2.2}
BURSTY_DETECTION_RATE, BURSTY_CLOSED_LOOP_RATE = 2.7e-7, 5.2e-7


def bursty_weight(name: str, spec: Any, options: Any) -> int:
    """:func:`section_weight` of the bursty-channel report's sections."""
    if name == "detection":
        det = spec.detector
        tpaths = options.threshold_paths or (det.paths if det is not None else 0)
        seconds = BURSTY_DETECTION_RATE * tpaths * (det.attack_time if det is not None else 0)
    elif name == "closed_loop":
        seconds = BURSTY_CLOSED_LOOP_RATE * options.paths * spec.simulation.steps
    else:
        seconds = BURSTY_SECONDS.get(name, 0.1)
    return max(1, round(100.0 * seconds))


#: Seconds of the unstable-plant report's sections (examples/unstable.toml, under load), the
#: attack per path.
UNSTABLE_SECONDS = {"analysis": 0.15, "design": 1.2}
UNSTABLE_ATTACK_PER_PATH = 9e-4


def unstable_weight(name: str, spec: Any, options: Any) -> int:
    """:func:`section_weight` of the unstable-plant report's sections."""
    seconds = (UNSTABLE_ATTACK_PER_PATH * options.paths if name == "attack"
               else UNSTABLE_SECONDS.get(name, 0.1))
    return max(1, round(100.0 * seconds))
