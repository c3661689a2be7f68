"""Every JSON block of docs/scenes.md is valid JSON, and every whole scene in it loads
and runs (from assets/scenes/, where its relative paths point), so the examples a user
copies keep working."""

import json
import re
from pathlib import Path

import numpy as np
import pytest

from paperpbd.scene import parse_scene, run_scene

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "scenes.md"


def _blocks():
    text = DOC.read_text()
    return re.findall(r"```json\n(.*?)```", text, flags=re.S)


def _values(block: str) -> list:
    """The JSON values of a block: one document, or several one after another."""
    dec, out, i = json.JSONDecoder(), [], 0
    while True:
        while i < len(block) and block[i].isspace():
            i += 1
        if i >= len(block):
            return out
        value, i = dec.raw_decode(block, i)
        out.append(value)


def _scenes():
    return [v for b in _blocks() for v in _values(b)
            if isinstance(v, dict) and "pattern" in v and "steps" in v]


def test_every_json_block_is_json():
    blocks = _blocks()
    assert len(blocks) >= 12
    for b in blocks:
        assert _values(b), b


@pytest.mark.parametrize("raw", _scenes(), ids=lambda r: r.get("description", "")[:40])
def test_every_scene_in_the_doc_loads_and_runs(raw):
    scene = parse_scene(raw, "docs/scenes.md", ROOT / "assets" / "scenes")
    run = run_scene(scene)
    assert np.isfinite(run.sim.positions).all()
    assert run.sim.frames > 0
    assert max(run.frame_max_strain) < 0.5  # an example, not a broken sheet


def test_the_scene_files_the_doc_names_are_its_examples():
    """``assets/scenes/NAME.json`` named under an example is that example, word for word
    (as JSON), so the picture's command plays what the doc shows."""
    text = DOC.read_text()
    named = sorted(set(re.findall(r"\(`assets/scenes/([a-z0-9_]+)\.json`; picture", text)))
    assert len(named) >= 5
    scenes = _scenes()
    for name in named:
        raw = json.loads((ROOT / "assets" / "scenes" / f"{name}.json").read_text())
        assert raw in scenes, name
