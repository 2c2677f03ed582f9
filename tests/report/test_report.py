"""The HTML report (issue 12): one self-contained, well-formed file with every section,
valid MathML for the equations and inline SVG plots, no network access."""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

import dynsim as ds
from dynsim.files.cli import main
from dynsim.report.html import SECTIONS

pytest.importorskip("matplotlib")

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
XHTML = "{http://www.w3.org/1999/xhtml}"
MATHML = "{http://www.w3.org/1998/Math/MathML}"
MATHML_TAGS = {"math", "mrow", "mi", "mn", "mo", "mfrac", "msup", "msub", "msubsup",
               "mfenced", "msqrt", "mroot", "mtable", "mtr", "mtd", "mover", "munder",
               "mtext", "mspace", "mstyle", "mpadded", "mphantom", "menclose"}


def test_the_pendulum_report_has_every_section_valid_mathml_and_inline_plots(tmp_path):
    out = tmp_path / "report.html"
    assert main(["report", str(EXAMPLES / "pendulum.toml"), "-o", str(out)]) == 0
    text = out.read_text()
    root = ET.fromstring(text.split("\n", 1)[1] if text.startswith("<!DOCTYPE") else text)
    ids = [s.get("id") for s in root.iter(f"{XHTML}section")]
    assert ids == list(SECTIONS)
    maths = list(root.iter(f"{MATHML}math"))
    assert len(maths) > 20
    for m in maths:
        for node in m.iter():
            assert node.tag.startswith(MATHML), node.tag
            assert node.tag[len(MATHML):] in MATHML_TAGS, node.tag
    svgs = [n for n in root.iter() if n.tag.endswith("}svg")]
    assert len(svgs) == 2  # the Bode diagram and the response
    # nothing to fetch: no external source, link or stylesheet
    assert not re.search(r'(src|href)\s*=\s*"(https?:)?//', text)
    assert "<script" not in text
    body = ET.tostring(root, encoding="unicode")
    assert "units: every term of every equation agrees" in body
    assert "coordinate theta" in body
    # theta' = theta_dot is written out, not evaluated to True
    state_space = [x for x in root.iter(f"{XHTML}section") if x.get("id") == "state-space"][0]
    shown = ET.tostring(state_space, encoding="unicode")
    assert "True" not in shown and len(list(state_space.iter(f"{MATHML}math"))) == 2


def test_a_state_space_report_says_which_sections_do_not_apply(tmp_path):
    model = ds.load(EXAMPLES / "mass_spring.toml")
    from dynsim.report.html import build

    text = build(model)
    root = ET.fromstring(text.split("\n", 2)[2])
    energies = [s for s in root.iter(f"{XHTML}section") if s.get("id") == "energies"][0]
    assert "not stated by energies" in ET.tostring(energies, encoding="unicode")
