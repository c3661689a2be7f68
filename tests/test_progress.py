"""The progress bar (tqdm): frames, max strain and time left on a terminal; silent when
the stream is not a terminal or when asked to be quiet."""

import io
import re

from paperpbd.progress import FrameBar
from paperpbd.scene import parse_scene, run_scene

SCENE = {"pattern": {"generator": "rectangle", "width": 1, "height": 0.25, "nx": 8, "ny": 2},
         "solver": {"method": "newton"},
         "steps": [{"grab": [{"near": [0, 0.125]}, {"near": [1, 0.125]}]},
                   {"drag": {"vertex": {"near": [1, 0.125]}, "to": [0.6, 0.125, 0.3],
                             "frames": 4}},
                   {"solve": {"tolerance": 1e-6}}]}


class Terminal(io.StringIO):
    def isatty(self):
        return True


def _play(stream, enabled=True):
    scene = parse_scene(SCENE, "s.json")
    with FrameBar(scene, enabled=enabled, stream=stream, mininterval=0) as bar:
        run = run_scene(scene, on_frame=bar)
    return run


def test_bar_on_a_terminal_shows_frames_strain_and_eta():
    out = Terminal()
    _play(out)
    text = out.getvalue()
    assert "5/5" in text  # 4 drag frames and the solve
    assert re.search(r"max strain \d\.\d\de[+-]\d\d", text)
    assert re.search(r"\d\d:\d\d<\d\d:\d\d", text)  # tqdm's elapsed<remaining


def test_bar_is_silent_when_piped_or_quiet():
    for stream, enabled in ((io.StringIO(), True), (Terminal(), False)):
        _play(stream, enabled)
        assert stream.getvalue() == ""


def test_frames_counted_match_the_frames_played():
    from paperpbd.progress import count_frames

    scene = parse_scene(SCENE, "s.json")
    assert count_frames(scene) == run_scene(scene).sim.frames == 5
