"""Sizes that cannot fit in memory or finish are refused at once, naming the largest that works.

Issue 24: ``attack --noise decoy:2147483648`` (one random generator per decoy
track), ``attack --paths 9223372036854775807``, a transient horizon of 1e6,
a 2000 x 2000 study grid and ``--timeout 1e300`` ran until killed (or until
an ``OverflowError`` once a cluster had started).  Each is now refused from
an estimate made before any allocation (models/eavesdroppers/sizes.py,
models/expectations/transient.py, design/studies/channel_grid.py,
design/distributed.py).  The timeout below is only a generous guard against
a hang; no wall time is asserted.
"""

import re
from pathlib import Path

import pytest

import eavesguard as eg
from eavesguard.design.distributed import MAX_TIMEOUT, check_cluster_args
from eavesguard.models.base.errors import SpecError, SpecTypeError
from eavesguard.models.eavesdroppers.sizes import (
    MAX_ATTACK_WORK,
    attack_memory_bytes,
    check_attack_size,
)
from eavesguard.models.expectations.transient import MAX_TRANSIENT_WORK, check_transient_size
from eavesguard.models.montecarlo.limits import MAX_MEMORY_BYTES
from eavesguard.models.system.spec import paper_example_path

from conftest import assert_one_line_error, run_cli

PAPER = paper_example_path().read_text(encoding="utf-8")
SMALL = ("--paths", "10", "--steps", "50", "--burn-in", "5")


def _horizon(tmp_path, horizon):
    path = tmp_path / "long.toml"
    path.write_text(re.sub(r"(?m)^horizon = .*$", f"horizon = {horizon}", PAPER),
                    encoding="utf-8")
    return str(path)


#: (label, argv, the refusal, text or pattern naming the largest size that works)
ROWS = [
    ("decoy 2^31", ("attack", "--noise", "decoy:2147483648", *SMALL),
     "track-path-steps, above the limit",
     re.compile(r"at most decoy:[\d,]+ fits at 10 paths x 50 steps")),
    ("decoy 2^53", ("attack", "--noise", "decoy:9007199254740992", *SMALL),
     "decoys must be at most 1,000,000,000,000,000", "rounds to 1 in double precision"),
    ("decoy 2^64", ("attack", "--noise", "decoy:18446744073709551616", *SMALL),
     "decoys must be at most", "at most 1,000,000,000,000,000"),
    ("decoy 1e30", ("attack", "--noise", "decoy:1e30", *SMALL),
     "the number of decoys must be an integer", "1e30"),
    ("decoy 3000 memory", ("attack", "--noise", "decoy:3000", *SMALL),
     "GiB of memory (most of it decoy tracks", re.compile(r"at most decoy:[\d,]+ fits")),
    ("paths 2^63-1", ("attack", "--paths", "9223372036854775807", "--steps", "200"),
     "track-path-steps, above the limit", re.compile(r"at most [\d,]+ paths fit at 200 steps")),
    ("paths 1e12", ("attack", "--paths", "1000000000000", "--steps", "200"),
     "track-path-steps, above the limit", re.compile(r"at most [\d,]+ paths fit at 200 steps")),
    ("simulate paths 1e12", ("simulate", "--paths", "1000000000000", "--steps", "200",
                             "--burn-in", "10"),
     "path-steps is above the limit of 1e+12", "at most 4,999,999,488 paths fit at 200 steps"),
    ("window 1e9", ("attack", "--window", "1000000000", *SMALL),
     "most of it mmse filters", re.compile(r"at most --window [\d,]+ fits")),
    ("attack timeout", ("attack", "--workers", "2", "--timeout", "1e300", *SMALL),
     "the Dask timeout must be at most 86,400 s", "got 1e+300 s"),
    ("simulate timeout", ("simulate", "--workers", "1", "--timeout", "1e300", *SMALL),
     "the Dask timeout must be at most 86,400 s", "(a day"),
    ("study timeout", ("study", "--gamma-bar", "0.3:0.9:3", "--gamma-e", "0.1:0.9:3",
                       "--workers", "1", "--timeout", "1e300"),
     "the Dask timeout must be at most 86,400 s", "(a day"),
    ("study 2000 x 2000", ("study", "--gamma-bar", "0.3:0.9:2000", "--gamma-e", "0.1:0.9:2000"),
     "the study grid has 2,000 x 2,000 = 4,000,000 points, above the limit of 1,000,000",
     "the largest square grid is 1,000 x 1,000, or 500 gamma_bar points with these 2,000"),
    ("transient horizon 1e6", ("transient", "{long}", "--h", "0.5"),
     "detector.horizon = 1,000,000 steps is too long for the exact transient",
     "the longest horizon at this plant size is 200,000 steps"),
    ("transient horizon 1e6 pfa", ("transient", "{long}"),
     "detector.horizon = 1,000,000 steps is too long", "200,000 steps"),
    ("design --transient 1e6", ("design", "--transient", "{long}"),
     "detector.horizon = 1,000,000 steps is too long", "200,000 steps"),
]


@pytest.mark.timeout(120)  # a guard against the old hang, not a speed test
@pytest.mark.parametrize("label, argv, refusal, largest", ROWS, ids=[r[0] for r in ROWS])
def test_too_large_is_refused_in_one_line_naming_what_fits(tmp_path, capsys, label, argv,
                                                           refusal, largest):
    long = _horizon(tmp_path, 1_000_000)
    argv = [a.replace("{long}", long) for a in argv]
    code, out, err = run_cli(capsys, *argv)
    assert_one_line_error(code, err, refusal)
    pattern = largest if isinstance(largest, re.Pattern) else re.compile(re.escape(largest))
    assert pattern.search(err), err
    assert out == ""


def test_the_named_largest_attack_size_is_accepted_and_one_more_is_not():
    """The binary search's answer is the boundary of the estimate (an independent recount)."""
    kw = dict(steps=200, n=2, m=2, decoys=[0, 0, 4], rows=9)
    with pytest.raises(SpecError, match=r"at most ([\d,]+) paths") as info:
        check_attack_size(paths=10**12, **kw)
    best = int(re.search(r"at most ([\d,]+) paths", str(info.value)).group(1).replace(",", ""))
    check_attack_size(paths=best, **kw)  # fits
    padded = -(-(best + 1) // 2048) * 2048
    too_big = (padded * 200 * 7 > MAX_ATTACK_WORK
               or sum(attack_memory_bytes(paths=best + 1, **kw).values()) > MAX_MEMORY_BYTES)
    assert too_big


def test_the_named_largest_decoy_count_is_accepted_and_one_more_is_not():
    kw = dict(paths=10, steps=50, n=2, m=2, rows=9)
    with pytest.raises(SpecError, match=r"at most decoy:([\d,]+) fits") as info:
        check_attack_size(decoys=[2**31], **kw)
    best = int(re.search(r"decoy:([\d,]+) fits", str(info.value)).group(1).replace(",", ""))
    check_attack_size(decoys=[best], **kw)
    with pytest.raises(SpecError):
        check_attack_size(decoys=[best + 1], **kw)


def test_the_longest_transient_horizon_is_accepted_and_one_more_is_not():
    longest = MAX_TRANSIENT_WORK // (2048 * 4)
    assert longest == 200_000
    check_transient_size(longest, 2)
    with pytest.raises(SpecError, match="the longest horizon at this plant size is 200,000"):
        check_transient_size(longest + 1, 2)
    with pytest.raises(SpecError, match="is 50,000 steps"):  # n = 4: a quarter of the steps
        check_transient_size(60_000, 4)


def test_the_dask_timeout_limit_is_inclusive():
    assert check_cluster_args(workers=1, timeout=MAX_TIMEOUT) == MAX_TIMEOUT
    with pytest.raises(SpecError, match="at most 86,400 s"):
        check_cluster_args(workers=1, timeout=MAX_TIMEOUT * 1.0001)


# --- eg.attack checks its own arguments (before any pilot or cluster) ----------------

API_ROWS = [
    ({"seed": -1}, SpecError, "seed must be an integer >= 0; got -1"),
    ({"seed": 1.5}, SpecTypeError, "seed must be an integer >= 0; got 1.5"),
    ({"seed": "1"}, SpecTypeError, "seed must be an integer >= 0; got '1'"),
    ({"seed": 2**63}, SpecError, "seed must be an integer from 0 to 9,223,372,036,854,775,807"),
    ({"paths": 10**12}, SpecError, "track-path-steps, above the limit"),
    ({"paths": 10**30}, SpecError, "paths must be an integer from 1 to"),  # eg.Run's check
    ({"noises": 3}, SpecTypeError, "noises must be a list of names"),
    ({"noises": ["paper", 4]}, SpecTypeError, "noises must be names (strings); got 4"),
    ({"eavesdroppers": ["tracks"], "noises": ["paper"]}, SpecError,
     "tracks run on decoy columns only"),
    ({"key": "RANDOM"}, SpecError, "the keyword for a fresh key is 'random', lower case"),
    ({"steps": "100"}, SpecTypeError, "steps must be an integer"),
]


@pytest.mark.timeout(120)
@pytest.mark.parametrize("kwargs, kind, match", API_ROWS, ids=[str(r[0]) for r in API_ROWS])
def test_eg_attack_refuses_bad_arguments_with_its_own_errors(paper_spec, kwargs, kind, match):
    base = dict(paths=10, steps=50, burn_in=5, eavesdroppers=["naive"], noises=["paper"])
    with pytest.raises(kind, match=re.escape(match)):
        eg.attack(paper_spec, **{**base, **kwargs})


@pytest.mark.timeout(300)
def test_eg_attack_takes_one_noise_as_a_string(paper_spec):
    """noises='paper' was read letter by letter ("unknown noise 'p'")."""
    r = eg.attack(paper_spec, noises="paper", eavesdroppers=["naive"], paths=10, steps=50,
                  burn_in=5)
    assert r.table.noises == ("paper",)


# --- gate thresholds: words, not -inf/inf (and not null without a word in JSON) -------------

@pytest.mark.parametrize("kind, level, meaning", [
    ("gated", float("-inf"), "rejects every packet"), ("gated", float("inf"),
                                                         "accepts every packet"),
    ("lr-gated", float("inf"), "rejects every packet"),
    ("lr-gated", float("-inf"), "accepts every packet"), ("gated", 2.5, "threshold"),
])
def test_gate_levels_are_said_in_words(kind, level, meaning):
    from eavesguard.models.eavesdroppers.table import gate_meaning

    assert gate_meaning(kind, level) == meaning


@pytest.mark.timeout(300)
def test_an_infinite_gate_level_prints_and_serialises_as_words(capsys):
    import json

    argv = ("attack", "--eavesdroppers", "gated,lr-gated", "--noise", "paper", *SMALL)
    code, out, err = run_cli(capsys, *argv)
    assert code == 0, err
    assert "inf" not in out.replace("info", "")  # the table says what the gate does
    code, out, err = run_cli(capsys, *argv, "--json")
    cells = json.loads(out)["cells"]
    assert {c["gate"] for c in cells} <= {"threshold", "accepts every packet",
                                         "rejects every packet"}
    for c in cells:
        assert (c["level"] is None) == (c["gate"] != "threshold")


# --- attack on specs without one plant or without mu ---------------------------------------

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


@pytest.mark.parametrize("name, match", [
    ("robust.toml", "the channel is given as intervals, so mu is designed"),
    ("multiplant.toml", "attack simulates one plant; this spec has 3 plants"),
])
def test_attack_names_why_a_spec_cannot_be_attacked(capsys, name, match):
    code, out, err = run_cli(capsys, "attack", str(EXAMPLES / name), *SMALL)
    assert_one_line_error(code, err, match)
    assert "attack needs a noise share:" not in err  # the old, causeless message


@pytest.mark.slow
@pytest.mark.timeout(600)
def test_attack_with_decoy_columns_only_runs_on_a_spec_with_mu_zero(tmp_path, capsys):
    """mu = 0 sends no i.i.d. noise; decoy columns have their own share K/(K+1)."""
    import json

    path = tmp_path / "mu0.toml"
    path.write_text(re.sub(r"(?m)^mu = 0\.8", "mu = 0.0", PAPER), encoding="utf-8")
    code, out, err = run_cli(capsys, "attack", str(path), "--noise", "decoy:1",
                             "--eavesdroppers", "naive", *SMALL, "--json")
    assert code == 0, err
    d = json.loads(out)
    assert d["noises"] == ["decoy:1"] and d["mu"] == {"decoy:1": 0.5}
    code, out, err = run_cli(capsys, "attack", str(path), "--noise", "paper", *SMALL)
    assert_one_line_error(code, err, "mu (the noise share of the paper and matched columns) "
                                     "must be in (0, 1); got 0.0")
