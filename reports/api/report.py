"""``eg.report(spec, out)``: the design report of a spec (``eavesguard report``).

The report's builder depends on the channel model (:data:`REPORT_BUILDERS`): i.i.d. and
interval channels get the full design report (:mod:`eavesguard.reports.document.build`),
Gilbert-Elliott chains the bursty report (:mod:`eavesguard.reports.document.sections.bursty`),
an unstable plant its own report (:mod:`eavesguard.reports.document.sections.unstable`),
which calls the commands of :mod:`eavesguard.reports.api.commands` for its sections.
"""

from __future__ import annotations

import importlib
from pathlib import Path
from typing import Any

from eavesguard.models.base.choices import ChannelModel
from eavesguard.models.base.validation import as_positive_int
from eavesguard.models.system.spec import Spec
from eavesguard.reports.api.channel_models import channel_api
from eavesguard.reports.api.commands import _optional, _spec

__all__ = ["report", "REPORT_BUILDERS"]

#: Channel model -> (module, function) that builds its report, imported on use.
REPORT_BUILDERS: dict[ChannelModel, tuple[str, str]] = {
    ChannelModel.IID: ("eavesguard.reports.document.build", "build_report"),
    ChannelModel.GILBERT_ELLIOTT: ("eavesguard.reports.document.sections.bursty",
                                   "build_bursty_report"),
}

#: The builder of the report of an unstable plant (docs/theory.md §13): no P_OP, so none of
#: the sections above apply.
UNSTABLE_BUILDER = ("eavesguard.reports.document.sections.unstable", "build_unstable_report")


def report(spec: Spec, out: str | Path, *, paths: int = 2000, threshold_paths: int | None = None,
           seed: int | None = None, progress: bool = False) -> Any:
    """Write the design report of a spec into the folder ``out`` (atomically).

    Parameters
    ----------
    spec : Spec
        The specification.
    out : path
        Report folder: ``report.html``, ``report.md``, ``data.json``, ``figures/``.
    paths : int
        Monte Carlo paths of the closed-loop and detection sections (at least 10).
    threshold_paths : int, optional
        Pre-change paths of the sampled threshold design (default: ``detector.paths``).
    seed : int, optional
        Root seed (default: ``simulation.seed``).
    progress : bool
        A progress bar on standard error naming the section at work, each section
        weighted by its expected cost (so the estimate is honest).

    Returns
    -------
    eavesguard.reports.document.build.ReportResult

    References
    ----------
    .. [1] M. J. Crimson, J. M. Kennedy and D. E. Quevedo, "Remote State Estimation with
       Privacy Against Active Eavesdroppers", arXiv:2211.13411, 2022,
       doi:10.48550/arXiv.2211.13411.
    .. [2] docs/cli.md: the report's sections.

    Examples
    --------
    >>> import eavesguard as eg, tempfile  # doctest: +SKIP
    >>> r = eg.report(eg.Spec.from_toml(None), tempfile.mkdtemp() + "/report", paths=100,
    ...               threshold_paths=500)  # doctest: +SKIP
    >>> sorted(f for f in r.files if not f.startswith("figures/"))  # doctest: +SKIP
    ['data.json', 'report.html', 'report.md']

    (Skipped here: it takes half a minute; the same example runs in docs/api.md's doctests.)
    """
    from eavesguard.design.threshold.design import MAX_PATHS as _MAX_PATHS
    from eavesguard.reports.document.build import ReportOptions
    from eavesguard.reports.progress import progress_bar
    from eavesguard.reports.render.folder import check_out

    spec = _spec(spec)
    channel_api(spec.channel).check_weight(spec)  # bursty reports do not weight yet
    check_out(out)  # before the computation: a path, and a folder it may write
    options = ReportOptions(paths=as_positive_int(paths, "paths", minimum=10,
                                                  maximum=_MAX_PATHS),
                            threshold_paths=_optional(threshold_paths, as_positive_int,
                                                      "threshold_paths", minimum=10,
                                                      maximum=_MAX_PATHS),
                            seed=_optional(seed, as_positive_int, "seed", minimum=0))
    module, name = (UNSTABLE_BUILDER if any(not p.stable for p in spec.plants)
                    else REPORT_BUILDERS[spec.channel.model])
    build = getattr(importlib.import_module(module), name)
    with progress_bar("eavesguard report", enabled=progress, counts=False) as bar:
        return build(spec, out, options, progress=bar)
