"""Progress of a scene played frame by frame (tqdm on stderr): frames, the current max
strain and the time left.  Shown on a terminal only: quiet when stderr is piped or
redirected, or when the caller asks for quiet."""

from __future__ import annotations

import sys


def count_frames(scene) -> int:
    """How many frames playing ``scene`` produces: a drag's frames (one for a jump), one per
    solve, and ``step.frames`` for other step kinds that have it (the rest, such as grab,
    release and the shaping steps, draw no frame).  Only the progress bar uses it."""
    n = 0
    for kind, step in scene.steps:
        if kind == "drag":
            n += max(step.frames, 1)
        elif kind == "solve":
            n += 1
        else:
            n += max(int(getattr(step, "frames", 0) or 0), 0)
    return n


class FrameBar:
    """A tqdm bar over a scene's frames; call it with the simulator after each frame.

    Args:
        scene: the loaded Scene (its frame count is the bar's total).
        enabled: False for --quiet; True shows the bar only when ``stream`` is a terminal.
        label: the bar's description.
        stream: where it is drawn (default stderr).
        mininterval: seconds between redraws.
    """

    def __init__(self, scene, enabled: bool = True, label: str = "frames", stream=None,
                 mininterval: float = 0.1):
        from tqdm import tqdm

        stream = stream or sys.stderr
        tty = hasattr(stream, "isatty") and stream.isatty()
        self.bar = tqdm(total=count_frames(scene), desc=label, unit="frame", file=stream,
                        disable=not (enabled and tty), dynamic_ncols=True, leave=False,
                        mininterval=mininterval)

    def __call__(self, sim) -> None:
        if self.bar.disable:
            return
        # max_strain is one pass over the edges (microseconds at 10k vertices)
        self.bar.set_postfix_str(f"max strain {sim.max_strain():.2e}", refresh=False)
        self.bar.update(1)

    def close(self) -> None:
        self.bar.close()

    def __enter__(self) -> FrameBar:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
