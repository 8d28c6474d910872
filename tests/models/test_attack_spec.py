"""Spec keys of docs/theory.md §5: decoy encodings and the design against an eavesdropper."""

from __future__ import annotations

import tomllib

import pytest

from eavesguard.models.base.errors import SpecError
from eavesguard.models.expectations.steady import steady_state
from eavesguard.models.system.spec import paper_example_path, parse_spec


def _doc(**sections):
    doc = tomllib.loads(paper_example_path().read_text())
    for name, table in sections.items():
        doc[name] = table
    return doc


def test_decoys_fix_mu():
    spec = parse_spec(_doc(encoding={"noise": "decoy", "decoys": 4}))
    assert spec.encoding.decoys == 4 and spec.encoding.mu == pytest.approx(0.8, abs=1e-15)
    spec = parse_spec(_doc(encoding={"noise": "decoy", "decoys": 3, "mu": 0.75}))
    assert spec.encoding.mu == 0.75


def test_decoy_noise_law_is_the_estimate_law(paper_plant):
    ss = steady_state(paper_plant, "decoy")
    assert ss.Sigma_noise == pytest.approx(ss.P_open_loop - ss.P_bar)


def test_design_keys():
    spec = parse_spec(_doc(design={"against": "certified", "eaves_epsilon": 0.1}))
    assert spec.design.against == "certified" and spec.design.eaves_epsilon == 0.1
    assert parse_spec(_doc()).design.against == "naive"


@pytest.mark.parametrize("encoding, match", [
    ({"noise": "decoy", "decoys": 0}, "encoding.decoys must be an integer number of decoy "
                                      "tracks >= 1; got 0"),
    ({"noise": "decoy", "decoys": 1.5}, "encoding.decoys must be an integer number"),
    ({"noise": "decoy", "decoys": "2"}, "encoding.decoys must be an integer number"),
    ({"noise": "decoy", "decoys": 1, "mu": 0.8}, r"encoding.mu = 0.8 does not match decoys = 1"
                                                 r".*mu = K/\(K\+1\) = 0.5.*by how often"),
    ({"noise": "decoy"}, 'encoding.noise = "decoy" needs encoding.decoys'),
    ({"noise": "paper", "decoys": 2}, 'encoding.decoys needs encoding.noise = "decoy"'),
    ({"noise": "white"}, "encoding.noise must be one of paper, matched, decoy"),
])
def test_bad_encoding(encoding, match):
    with pytest.raises(SpecError, match=match):
        parse_spec(_doc(encoding=encoding))


@pytest.mark.parametrize("design, match", [
    ({"eaves_epsilon": 1.0}, r"design.eaves_epsilon must be in \[0, 1\)"),
    ({"eaves_epsilon": -0.1}, "design.eaves_epsilon must be >= 0"),
    ({"against": "smart"}, "design.against must be one of 'naive', 'mmse', 'certified'"),
])
def test_bad_design(design, match):
    with pytest.raises(SpecError, match=match):
        parse_spec(_doc(design=design))
