"""Hostile values in the fields of a spec and in the Python API's constructors (issue 24).

Each row is an input that once reached a user as a built-in error
(``OverflowError`` from a 400-digit integer, a ``ComplexWarning`` and a
dropped imaginary part, ``b'0.5'`` read as 0.5, a reversed interval built
without a word): the contract is one :class:`SpecError` (or
:class:`SpecTypeError`) naming the field, checked once where the spec
object is built, and through the command line one line with status 2.
"""

import re
import warnings
from pathlib import Path

import numpy as np
import pytest

import eavesguard as eg
from eavesguard.models.base.errors import SpecError, SpecTypeError
from eavesguard.models.system.encoding import MAX_DECOYS, decoy_mu
from eavesguard.models.system.spec import paper_example_path

from conftest import assert_one_line_error, run_cli

PAPER = paper_example_path().read_text(encoding="utf-8")
BURSTY = (Path(__file__).resolve().parents[2] / "examples" / "bursty.toml").read_text(
    encoding="utf-8")
BIG = "9" * 400


def _sub(text, pattern, repl):
    out, count = re.subn(pattern, repl, text, count=1, flags=re.M)
    assert count == 1, pattern
    return out


def _spec(tmp_path, text):
    path = tmp_path / "spec.toml"
    path.write_text(text, encoding="utf-8")
    return str(path)


#: (label, spec text, the field the message must name)
SPEC_ROWS = [
    ("A", _sub(PAPER, r"^A = \[\[0\.5,", f"A = [[{BIG},"), "plant 'paper'.A"),
    ("Q", _sub(PAPER, r"^Q = 0\.01", f"Q = {BIG}"), "plant 'paper'.Q"),
    ("mu", _sub(PAPER, r"^mu = 0\.8", f"mu = {BIG}"), "encoding.mu"),
    ("kappa", _sub(PAPER, r"^kappa = 5e-6", f"kappa = {BIG}"), "detector.kappa"),
    ("legit_budget", _sub(PAPER, r"^legit_budget = 0\.9", f"legit_budget = {BIG}"),
     "design.legit_budget"),
    ("eaves_epsilon", _sub(PAPER, r"^objective = .*$",
                           f'objective = "difference"\neaves_epsilon = {BIG}'),
     "design.eaves_epsilon"),
    ("decoys", _sub(_sub(PAPER, r"^mu = 0\.8.*$", ""), r"^noise = .*$",
                    f'noise = "decoy"\ndecoys = {BIG}'), "encoding.decoys"),
    ("decoys 2^53", _sub(_sub(PAPER, r"^mu = 0\.8.*$", ""), r"^noise = .*$",
                         'noise = "decoy"\ndecoys = 9007199254740992'), "encoding.decoys"),
    ("noise scale", _sub(PAPER, r"^noise = .*$", f"noise = {BIG}"), "encoding.noise"),
]
SPEC_ROWS.append(("p_bg", _sub(BURSTY, r"p_gb = 0\.1, p_bg = 0\.3",
                               f"p_gb = 0.1, p_bg = {BIG}"), "channel.gamma_e.p_bg"))


@pytest.mark.parametrize("label, text, field", SPEC_ROWS, ids=[r[0] for r in SPEC_ROWS])
def test_huge_integers_in_float_fields_are_one_line_errors(tmp_path, capsys, label, text,
                                                           field):
    code, out, err = run_cli(capsys, "analyse", _spec(tmp_path, text))
    assert_one_line_error(code, err, field)
    assert "internal error" not in err and out == ""
    assert "digits" in err or "double precision" in err or "at most" in err


def test_decoys_at_two_to_the_53_would_make_mu_exactly_one():
    """Why the bound: K/(K+1) rounds to 1.0 at K = 2^53, and stays below 1 at the limit."""
    assert decoy_mu(2**53) == 1.0
    assert decoy_mu(MAX_DECOYS) < 1.0
    assert 1.0 - decoy_mu(MAX_DECOYS) == pytest.approx(1.0 / (MAX_DECOYS + 1), rel=0.2)


def test_the_largest_decoy_count_is_accepted(tmp_path, capsys):
    text = _sub(_sub(PAPER, r"^mu = 0\.8.*$", ""), r"^noise = .*$",
                f'noise = "decoy"\ndecoys = {MAX_DECOYS}')
    code, out, err = run_cli(capsys, "analyse", _spec(tmp_path, text), "--json")
    assert code == 0, err
    assert "internal error" not in err


@pytest.mark.parametrize("noise", [f"decoy:{BIG}", "decoy:9007199254740992"])
def test_attack_decoys_beyond_double_precision_are_refused(capsys, noise):
    code, out, err = run_cli(capsys, "attack", "--noise", noise, "--paths", "10",
                             "--steps", "50", "--burn-in", "5")
    assert_one_line_error(code, err, "decoys must be at most")


BIG_INT = 10**400
EYE = np.eye(2)

#: (label, call, error type, text the message must hold)
API_ROWS = [
    ("Plant A 400 digits", lambda: eg.Plant(A=[[BIG_INT, 0], [0, 0.5]], C=EYE, Q=0.01, R=0.01),
     SpecError, "plant.A must have entries within double precision"),
    ("Plant Q 400 digits", lambda: eg.Plant(A=0.5 * EYE, C=EYE, Q=BIG_INT, R=0.01),
     SpecError, "plant.Q"),
    ("Plant complex A", lambda: eg.Plant(A=np.array([[0.5 + 1j, 0], [0, 0.5]]), C=EYE, Q=0.01,
                                         R=0.01),
     SpecTypeError, "complex numbers are not accepted"),
    ("Plant bytes in A", lambda: eg.Plant(A=[[b"0.5", 0], [0, 0.5]], C=EYE, Q=0.01, R=0.01),
     SpecTypeError, "plant.A must be a matrix of numbers"),
    ("Plant bytes array", lambda: eg.Plant(A=np.array([[b"0.5", b"0"], [b"0", b"0.5"]]), C=EYE,
                                           Q=0.01, R=0.01),
     SpecTypeError, "plant.A must be a matrix of numbers"),
    ("Plant bytes Q", lambda: eg.Plant(A=0.5 * EYE, C=EYE, Q=b"0.01", R=0.01),
     SpecTypeError, "plant.Q"),
    ("Channel 400 digits", lambda: eg.Channel(gamma=BIG_INT, gamma_bar=0.5, gamma_e=0.3),
     SpecError, "channel.gamma must be a number in (0, 1)"),
    ("Channel bytes", lambda: eg.Channel(gamma=b"0.2", gamma_bar=0.5, gamma_e=0.3),
     SpecTypeError, "channel.gamma must be a number in (0, 1); got b'0.2'"),
    ("Channel complex", lambda: eg.Channel(gamma=0.2 + 0j, gamma_bar=0.5, gamma_e=0.3),
     SpecTypeError, "channel.gamma"),
    ("Interval reversed", lambda: eg.Interval(0.35, 0.25),
     SpecError, "an Interval must have lo <= hi; got Interval(0.35, 0.25)"),
    ("Interval 400 digits", lambda: eg.Interval(0.1, BIG_INT), SpecError, "Interval.hi"),
    ("Interval text", lambda: eg.Interval("0.1", 0.2), SpecTypeError, "Interval.lo"),
    ("GilbertElliott 400 digits", lambda: eg.GilbertElliott(0.1, 0.9, 0.1, BIG_INT),
     SpecError, "p_bg must be a number in [0, 1]"),
]


@pytest.mark.parametrize("label, call, kind, match", API_ROWS, ids=[r[0] for r in API_ROWS])
def test_api_constructors_refuse_hostile_numbers(label, call, kind, match):
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no ComplexWarning on the way
        with pytest.raises(kind, match=re.escape(match)):
            call()


def test_channel_takes_numpy_scalars_as_plant_does():
    """eg.Plant takes np.array(0.01) for Q; eg.Channel takes 0-d arrays and numpy floats too."""
    ch = eg.Channel(gamma=np.float64(0.2), gamma_bar=np.array(0.5), gamma_e=np.float32(0.25))
    assert (ch.gamma, ch.gamma_bar, ch.gamma_e) == (0.2, 0.5, 0.25)
    assert type(ch.gamma_bar) is float
    with pytest.raises(SpecTypeError, match="channel.gamma_e must be a number"):
        eg.Channel(gamma=0.2, gamma_bar=0.5, gamma_e=np.array([0.3, 0.4, 0.5]))


def test_an_interval_in_order_still_builds():
    iv = eg.Interval(0.25, 0.35)
    assert (iv.lo, iv.hi) == (0.25, 0.35)
    assert eg.Interval(0.3, 0.3).nominal == 0.3


# --- A with huge entries: refused by a bound computed from the data, whatever rho(A) -------

@pytest.mark.parametrize("entry, least", [("1e200", "beyond 1.8e308"), ("1e150", "1e+298")])
def test_a_with_huge_entries_names_the_covariance_scale_not_instability(tmp_path, capsys,
                                                                         entry, least):
    """rho(A) = 0.5: the cause is P_OP >= Q + A Q A' (about 1e-2 x entry^2), not stability."""
    text = _sub(PAPER, r"^A = .*$", f"A = [[0.5, {entry}], [0.0, 0.5]]")
    code, out, err = run_cli(capsys, "analyse", _spec(tmp_path, text))
    assert_one_line_error(code, err, f"plant 'paper'.A has entries up to {float(entry):.3g}")
    assert least in err and "whatever the spectral radius" in err
    assert "instability" not in err and "SVD" not in err


def test_a_just_inside_the_scale_is_analysed(capsys):
    """lambda_min(Q) |a_1|^2 = 1e-2 x 1e100 = 1e98 <= 1e100: accepted, and the bound is honest
    (P_OP's first diagonal entry, from the closed form of the 2 x 2 Lyapunov sum, is above it)."""
    A = np.array([[0.5, 1e50], [0.0, 0.5]])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the rank test of observability at this scale
        plant = eg.Plant(A=A, C=EYE, Q=0.01, R=0.01)
    # P_OP = sum_k A^k Q A'^k; A^k = [[0.5^k, k 0.5^(k-1) 1e50], [0, 0.5^k]]
    p11 = sum(0.01 * (0.25**k + (k * 0.5 ** (k - 1) * 1e50) ** 2) for k in range(400))
    assert p11 >= 0.01 * 1e100
    assert plant.spectral_radius == pytest.approx(0.5)


# --- a Gilbert-Elliott eavesdropper that loses every packet ---------------------------------

@pytest.mark.slow
def test_an_eavesdropper_that_never_receives_is_named_as_the_cause(tmp_path, capsys):
    text = _sub(BURSTY, r"^gamma_e = \{ model = \"gilbert-elliott\", loss = \[0\.1, 0\.9\]",
                'gamma_e = { model = "gilbert-elliott", loss = [1, 1]')
    path = _spec(tmp_path, text)
    code, out, err = run_cli(capsys, "analyse", path)
    assert_one_line_error(code, err, "channel.gamma_e loses every packet")
    assert "noise covariance" not in err  # the old message blamed the noise
    code, out, err = run_cli(capsys, "design", path, "--json")  # was a ZeroDivisionError
    assert code == 0, err
    import json

    d = json.loads(out)
    assert d["mu"] == 0.0  # J_e = tr P_OP for every mu: the confidentiality bound costs nothing
    row = d["plants"][0]
    assert row["J_e"] == pytest.approx(row["trace_P_open_loop"], rel=1e-12)


# --- text the terminal or the file system cannot hold -------------------------------------

def test_a_non_ascii_plant_name_prints_on_an_ascii_stdout(tmp_path):
    """PYTHONIOENCODING=ascii: the name prints with escapes instead of UnicodeEncodeError."""
    import os
    import subprocess
    import sys

    text = _sub(PAPER, r'^name = "paper"', 'name = "Pl\u00e4nt \u00e9lan"')
    exe = Path(sys.executable).with_name("eavesguard")
    r = subprocess.run([str(exe), "analyse", _spec(tmp_path, text)], capture_output=True,
                       env={**os.environ, "PYTHONIOENCODING": "ascii"}, timeout=300)
    assert r.returncode == 0, r.stderr
    assert b"Pl\\xe4nt \\xe9lan" in r.stdout
    assert b"internal error" not in r.stderr and b"Traceback" not in r.stderr


def test_a_file_name_that_is_not_utf8_is_shown_with_escapes(tmp_path):
    """The spec's source keeps the bytes it can and escapes the rest (report wrote it as UTF-8)."""
    import os

    from eavesguard.models.base.validation import printable
    from eavesguard.models.system.spec import load_spec

    raw = os.fsencode(str(tmp_path)) + b"/bad\xff.toml"
    with open(raw, "wb") as f:
        f.write(PAPER.encode())
    spec = load_spec(os.fsdecode(raw))
    assert spec.source.endswith("/bad\\xff.toml")
    spec.source.encode("utf-8")  # writable anywhere
    assert printable("caf\u00e9") == "caf\u00e9"  # valid text untouched
    assert printable("\ud800x") == "\\ud800x"  # a surrogate that is no escaped byte


def test_a_bare_command_line_prints_a_short_usage(capsys):
    code, out, err = run_cli(capsys)
    assert code == 2 and out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 2, err
    assert lines[0].startswith("usage: eavesguard")
    assert lines[1].startswith("eavesguard: error: give a command, one of analyse, simulate")


@pytest.mark.parametrize("label, call", [
    ("Spec.from_toml(3)", lambda: eg.Spec.from_toml(3)),
    ("Spec.from_toml([...])", lambda: eg.Spec.from_toml(["paper.toml"])),
    ("example_path(3)", lambda: eg.example_path(3)),
    ("report(out=3)", lambda: eg.report(eg.Spec.from_toml(), out=3)),
    ("report(out=None)", lambda: eg.report(eg.Spec.from_toml(), out=None)),
    ("reproduce(out=3)", lambda: eg.reproduce(out=3)),
    ("study(out=3)", lambda: eg.study(eg.Spec.from_toml(), gamma_bar=[0.3, 0.6],
                                      gamma_e=[0.2, 0.4], out=3)),
], ids=lambda v: v if isinstance(v, str) else "")
def test_path_arguments_of_the_wrong_type_are_spec_type_errors(label, call):
    """A plain TypeError ('expected str, bytes or os.PathLike') named no argument."""
    with pytest.raises(SpecTypeError, match=r"must be a (path|string)"):
        call()


def test_path_arguments_take_bytes_and_path_objects(tmp_path):
    from eavesguard.models.base.validation import as_path

    assert as_path(tmp_path, "out") == str(tmp_path)
    assert as_path(b"/tmp/x", "out") == "/tmp/x"
    with pytest.raises(SpecError, match="out must be a path; got an empty string"):
        as_path("", "out")
