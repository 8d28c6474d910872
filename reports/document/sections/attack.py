"""Report section "Against an eavesdropper who knows the scheme" (docs/theory.md §5).

The attack table (every eavesdropper against the ``paper``, ``matched`` and
``decoy:K`` encodings on the same paths), the error against steps after the
switch with the certificate ``L_K(s)``, and the error against ``mu`` for each
encoding.  The numbers come from :mod:`eavesguard.models.eavesdroppers.table`; the
naive rows keep saying "naive".
"""

from __future__ import annotations

from typing import Any

import numpy as np

from eavesguard.models.base.errors import SpecError
from eavesguard.models.eavesdroppers.decoys import certificate_steady, oracle_error
from eavesguard.models.eavesdroppers.labelled import labelled_floor
from eavesguard.models.eavesdroppers.table import simulate_attack
from eavesguard.models.expectations.steady import legit_error_trace
from eavesguard.models.system.indicator import resolve_key
from eavesguard.reports.document.context import Context
from eavesguard.reports.render import figures_attack
from eavesguard.reports.render.document import Block, Figure, Heading, Paragraph, Table, fmt

__all__ = ["section_attack", "STEPS", "BURN_IN", "MU_GRID", "DECOY_GRID"]

#: Steps after the switch simulated, and the burn-in of the steady averages.
STEPS, BURN_IN = 160, 50
#: Shares of the error-against-mu figure (i.i.d. noise) and decoy counts; its runs are
#: shorter (``SWEEP_STEPS``, at most ``SWEEP_PATHS`` paths).
MU_GRID = (0.5, 0.7, 0.8, 0.9)
DECOY_GRID = (1, 2, 4, 9)
SWEEP_STEPS, SWEEP_BURN_IN, SWEEP_PATHS = 100, 40, 1000
_HEADING = "Against an eavesdropper who knows the scheme"


def _omitted(ctx: Context, why: str) -> tuple[list[Block], dict]:
    ctx.notes.append(f"section '{_HEADING}' omitted: {why}")
    return [Heading(_HEADING), Paragraph(f"Omitted: {why}.")], {"available": False}


def _run(ctx: Context, *, sweep: bool = False, **kw: Any):
    ch = ctx.channel
    key, _ = resolve_key(ctx.spec.encoding.key, ctx.seed)
    paths = max(ctx.options.paths, 2)
    size = (dict(paths=min(paths, SWEEP_PATHS), steps=SWEEP_STEPS, burn_in=SWEEP_BURN_IN)
            if sweep else dict(paths=paths, steps=STEPS, burn_in=BURN_IN))
    return simulate_attack(ctx.ss(0), gamma_e=ch.gamma_e, gamma_bar=ch.gamma_bar,
                           seed=ctx.seed + 2, key=key, **size, **kw)


def _ratios(tab) -> dict[str, dict[str, float | None]]:
    """Per encoding: the user's J, the oracle and L_K as ratios to ``tr P_OP`` (shown and kept)."""
    tr = tab.trace_P_open_loop
    return {nz: {"J": tab.J[nz] / tr, "oracle": tab.oracle[nz] / tr,
                 "certificate": tab.certificate[nz]["full"] / tr if nz in tab.certificate
                 else None}
            for nz in tab.noises}


def _table_blocks(tab, ratios) -> list[Block]:
    rows = []
    for c in tab.cells:
        rows.append((c.noise, c.eavesdropper + (" (the paper's)" if c.eavesdropper == "naive"
                                                else ""),
                     fmt(c.mse), f"[{fmt(c.mse_ci[0])}, {fmt(c.mse_ci[1])}]",
                     fmt(c.ratio), fmt(c.gain)))
    extra = [(nz, fmt(r["J"]), fmt(r["oracle"]),
              "-" if r["certificate"] is None else fmt(r["certificate"]))
             for nz, r in ratios.items()]
    return [Table(header=("encoding", "eavesdropper", "error", "95% CI", "/ tr P_OP",
                          "gain vs user"), rows=tuple(rows)),
            Table(header=("encoding", "user J / tr P_OP", "oracle (analytic) / tr P_OP",
                          "L_K / tr P_OP"), rows=tuple(extra))]


def _mu_curves(ctx: Context, W: dict) -> tuple[list, dict]:
    """mmse error (measured) against mu per encoding, with the user's J and the floors."""
    ss, ch = ctx.ss(0), ctx.channel
    curves, data = [], {}
    for nz, color in (("paper", "tab:orange"), ("matched", "tab:red")):
        vals = [_run(ctx, sweep=True, mu=m, noises=(nz,), eavesdroppers=("mmse",),
                     window=W.get(nz)).cell(nz, "mmse").mse for m in MU_GRID]
        curves.append((f"mmse eavesdropper, {nz} noise (measured)", np.array(MU_GRID),
                       np.array(vals), {"color": color}))
        data[nz] = {"mu": list(MU_GRID), "mmse": vals}
    dmu = np.array([k / (k + 1.0) for k in DECOY_GRID])
    vals = [_run(ctx, sweep=True, mu=0.5, noises=(f"decoy:{k}",), eavesdroppers=("mmse",),
                 window=W.get("decoy"), hypotheses=W.get("hypotheses"))
            .cell(f"decoy:{k}", "mmse").mse for k in DECOY_GRID]
    cert = [certificate_steady(ss, k) for k in DECOY_GRID]
    lab = [labelled_floor(ss, k, ch.gamma_e) for k in DECOY_GRID]  # docs/theory.md §5.3
    curves += [("mmse eavesdropper, decoys (exact filter; measured)", dmu, np.array(vals),
                {"color": "tab:green"}),
               ("decoys: labelled floor L_lab at mu = K/(K+1) (every eavesdropper without "
                "the key)", dmu, np.array(lab), {"color": "black", "lw": 2, "marker": "o"}),
               ("decoys: full-information floor L_K (weaker)", dmu, np.array(cert),
                {"color": "black", "lw": 1, "ls": "--"}),
               ("oracle (told u_k; analytic)", np.array(MU_GRID),
                np.asarray(oracle_error(ss, ch.gamma_e, np.array(MU_GRID))),
                {"color": "tab:grey", "ls": ":"}),
               ("user J (Lemma 2)", np.array(MU_GRID),
                np.asarray(legit_error_trace(ss, ch.gamma_bar, np.array(MU_GRID))),
                {"color": "tab:blue", "lw": 2})]
    data["decoy"] = {"decoys": list(DECOY_GRID), "mu": dmu.tolist(), "mmse": vals,
                     "certificate": cert, "labelled_floor": lab, "window": W.get("decoy"),
                     "hypotheses": W.get("hypotheses")}
    data["size"] = {"paths": min(max(ctx.options.paths, 2), SWEEP_PATHS), "steps": SWEEP_STEPS,
                    "burn_in": SWEEP_BURN_IN}
    return curves, data


def _at_designed_mu(tab, encoding: str | None, mu: float) -> dict | None:
    """The measured MMSE eavesdropper of the designed encoding at the designed ``mu``."""
    if encoding is None or encoding not in tab.noises:
        return None
    c = tab.cell(encoding, "mmse")
    tr = tab.trace_P_open_loop
    return {"encoding": encoding, "mu": tab.mu[encoding], "mmse": c.mse,
            "ci": list(c.mse_ci), "ratio": c.ratio, "ci_ratio": [v / tr for v in c.mse_ci],
            "gain": c.gain, "paths": tab.paths, "steps": tab.steps}


def section_attack(ctx: Context) -> tuple[list[Block], dict]:
    """The attack table, error after the switch with ``L_K(s)``, error against ``mu``."""
    if ctx.spec.multi_plant:
        return _omitted(ctx, "the spec has several plants (the table is for one)")
    try:
        ctx.spec.channel.require_iid("the attack table")
    except SpecError as exc:
        return _omitted(ctx, str(exc))
    mu = ctx.mu
    if mu is None or not 0.0 < mu < 1.0:
        return _omitted(ctx, "no mu in (0, 1) (no design and no encoding.mu)")
    enc = ctx.encoding
    K = int(enc.split(":")[1]) if enc and enc.startswith("decoy:") else max(
        1, round(mu / (1.0 - mu)))  # the designed decoy count, else the nearest to mu
    dec = f"decoy:{K}"
    tab = _run(ctx, mu=mu, noises=("paper", "matched", dec))
    tr = tab.trace_P_open_loop
    at_mu = _at_designed_mu(tab, enc, mu)
    s = np.arange(tab.steps)
    series = [(f"{e} ({dec})", tab.cell(dec, e).step_mean,
               {"color": c, **({"ls": "-."} if e == "naive" else {})})
              for e, c in (("naive", "tab:orange"), ("mmse", "tab:green"),
                           ("tracks", "tab:purple"), ("full", "tab:brown"))]
    name = "attack_after_switch.png"
    figures_attack.error_after_switch(
        ctx.figure(name), s=s, series=series, certificate=tab.certificate_steps[dec],
        labelled=tab.labelled_steps[dec], trace_open_loop=tr,
        title=f"plant {ctx.spec.plant.name}: {dec}, after the switch")
    ratios = _ratios(tab)
    W = {nz: v["window"] for nz, v in tab.windows.items()}
    W["decoy"] = W.get(dec)
    W["hypotheses"] = tab.windows.get(dec, {}).get("hypotheses")  # the table's, for the sweep
    curves, mu_data = _mu_curves(ctx, W)
    name_mu = "attack_vs_mu.png"
    figures_attack.error_against_mu(ctx.figure(name_mu), curves=curves, trace_open_loop=tr,
                                    title=f"plant {ctx.spec.plant.name}: error against mu")
    blocks: list[Block] = [
        Heading(_HEADING),
        Paragraph("The J_e of the other sections is the **naive** eavesdropper's, which trusts "
                  "every packet. An eavesdropper who knows the scheme (everything but the key) "
                  "never does worse than open loop. Rows: `naive`; `open-loop`; `oracle` (told "
                  "u_k, a floor); `gated` and `lr-gated` (the threshold best on the pilot, "
                  "the first block of paths); `gpb1`; `mmse` (the "
                  "exact Bayes eavesdropper: a mixture over the last real packet for i.i.d. "
                  "noise, a filter over which packets share a track for decoys, its heaviest "
                  "sets kept, bounded below by `tracks`); for decoys "
                  "`tracks` (told each packet's track) and `full` (every track, every step). "
                  f"All on the same {tab.paths} paths x {tab.steps} steps (burn-in "
                  f"{tab.burn_in}, seed {tab.seed}); gain vs user = (tr P_OP - error) / "
                  "(tr P_OP - J). The certificate L_K is proved for every eavesdropper "
                  "without the key (the tracks are exchangeable); the other rows are measured."),
        *((Paragraph("Error weight W (the theory, sections 11.3 and 5.3): every error, J, oracle, "
                     "tr P_OP and floor of this section is tr(W E[e e']); the eavesdroppers' "
                     "estimates do not depend on W, and L_lab stays their floor."),)
          if ctx.spec.plant.W is not None else ()),
        *_table_blocks(tab, ratios),
        Figure(f"figures/{name}", f"Mean error against steps after the switch, {dec}: the "
               "naive, mmse, tracks and full-information eavesdroppers (measured) above the "
               "certificate L_K(s).", "error after the switch"),
        Figure(f"figures/{name_mu}", "Steady error against mu: the mmse eavesdropper for "
               "paper and matched noise and for decoys (measured on "
               f"{mu_data['size']['paths']} paths x {SWEEP_STEPS} steps each), the "
               "labelled floor L_lab at mu = K/(K+1) (every eavesdropper without the key), "
               "the weaker full-information floor L_K, the oracle and the user's J "
               "(analytic).", "error against mu")]
    data = {"available": True, "at_designed_mu": at_mu, "table": tab.to_dict(series=True),
            "ratios": ratios,
            "against_mu": mu_data}
    return blocks, data
