"""The live window: a scene plays, then the user drags handles and the sheet follows.

- The scene's steps play first, frame by frame, drawn exactly as off-screen playback
  draws them (the same ``SheetView``, camera and handles).
- Then every grabbed vertex gets a sphere widget; dragging one moves that vertex's
  target and the sheet follows live (one solver frame per widget event).
- ``p`` over the sheet grabs the vertex nearest the picked point (a new handle).
- Keys: ``m`` cycles the shaping mode free / cylinder / cone (cylinder and cone need
  ``paperpbd.shaping`` and exactly two handles: moving one first reshapes the sheet into
  that developable surface, then the solver cleans up), ``r`` releases the selected
  handle (the last one moved or grabbed), ``s`` saves the current state as a mesh
  (point data ``rest`` and ``uv``), ``h`` prints the keys.
- Assembly keys (patterns with creases or seams): ``]`` / ``[`` fold every crease a
  tenth further / back (the fold fraction: each crease at that fraction of its pattern
  angle), ``z`` / ``x`` zip every seam a quarter further / open it back (never below
  what the scene glued); each press animates over ``KEY_FRAMES`` solver frames.

The logic lives in methods that do not need a display (``move_handle``, ``grab_vertex``,
``release_selected``, ``cycle_mode``, ``save``, ``set_fold``, ``set_zip``), so it is
tested off-screen.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from paperpbd.render.offscreen import make_plotter, sheet_view_for
from paperpbd.render.view import View

MODES = ("free", "cylinder", "cone")
HELP = ("drag the orange handles; p: grab the point under the mouse; m: shaping mode; "
        "r: release the selected handle; ]/[: fold more/less; z/x: zip/unzip seams; "
        "s: save the state; q: quit")
#: solver frames one fold or zip key press is animated over
KEY_FRAMES = 10
#: how far one press moves the fold fraction and the zip fraction
FOLD_STEP = 0.1
ZIP_STEP = 0.25


class LiveWindow:
    """A scene in a (live or off-screen) pyvista window.

    Args:
        scene: a loaded Scene.
        view: camera, window size, strain map (default: the scene's ``view`` section).
        save_path: where ``s`` writes the state (any mesh format ``write_mesh`` takes).
        off_screen: draw into an off-screen buffer (tests; no widgets are shown).
        out: where messages go.
        progress: a progress bar on stderr (a terminal only) while the scene plays.
    """

    def __init__(self, scene, view: View | None = None, save_path: Path | None = None,
                 off_screen: bool = False, out=None, progress: bool = True):
        self.scene = scene
        self.view = view or scene.extras.get("view") or View()
        self.save_path = Path(save_path) if save_path is not None else Path("state.vtu")
        self.off_screen = off_screen
        self.progress = progress
        self.out = out or sys.stdout
        self.plotter = make_plotter(self.view, off_screen=off_screen)
        self.sim = scene.simulator()
        self.sheet_view = sheet_view_for(self.plotter, scene.pattern, self.sim.positions,
                                         self.view)
        self.modes = MODES
        self.mode = "free"
        self.selected: int | None = None
        self._base: np.ndarray | None = None  # where the current shaped drag started
        self.widgets: dict[int, object] = {}
        self.status = None
        self.live = False
        self.fold_fraction = 0.0  # of every crease's pattern angle (keys ] and [)
        self.zip_fraction = 0.0  # of every seam's length (keys z and x)
        self._glued: np.ndarray | None = None  # glue scales the scene left (kept on)

    # ------------------------------------------------------------------ drawing

    def redraw(self, handles: bool = True) -> None:
        """Update the sheet (and the drawn handles, where no widgets stand in for them)."""
        grabbed = self.sim.control.grabbed if handles and not self.widgets else ()
        self.sheet_view.update(self.sim.positions, grabbed)
        if self.live:
            self.plotter.update()
        else:
            self.plotter.render()

    def _say(self, text: str) -> None:
        print(text, file=self.out)
        if self.status is not None:
            self.status.SetText(2, text)  # upper-left corner
            if self.live:
                self.plotter.render()

    # ------------------------------------------------------------------ the scene

    def play(self) -> None:
        """Play the scene's steps frame by frame; the window's simulator is the result."""
        from paperpbd.progress import FrameBar
        from paperpbd.scene import run_scene

        with FrameBar(self.scene, enabled=self.progress, label="playing") as bar:
            def on_frame(sim) -> None:
                self.sim = sim
                self.redraw()
                bar(sim)

            run = run_scene(self.scene, on_frame=on_frame)
        self.sim = run.sim
        self._sync_assembly()
        self.redraw()

    def _sync_assembly(self) -> None:
        """Fold and zip fractions from the simulator's controls (after the scene)."""
        crease = self.sim.model.row("crease")
        if crease is not None:
            full = crease.target
            now = self.sim.control.row_target.get("crease", np.zeros(len(full)))
            driven = np.abs(full) > 0
            self.fold_fraction = float(np.median(now[driven] / full[driven])) \
                if driven.any() else 0.0
        glue = self.sim.model.row("glue")
        if glue is not None:
            self._glued = self.sim.control.row_scale.get("glue", np.zeros(len(glue))).copy()
            self.zip_fraction = 0.0

    # ------------------------------------------------------------------ interaction

    def move_handle(self, vertex: int, centre) -> None:
        """Move a grabbed vertex's target to ``centre`` (3,) and run one frame."""
        centre = np.asarray(centre, dtype=np.float64)
        g = [int(v) for v in self.sim.control.grabbed]
        if vertex not in g:
            return
        if self.selected != vertex:
            self._base = None  # a new handle: its shaped drag starts from the state now
        self.selected = int(vertex)
        self.sim.set_target(vertex, centre)
        if self.mode != "free" and len(g) == 2:
            self._shape(g, vertex)
        self.sim.step()
        self.redraw()

    def _shape(self, g: list[int], vertex: int) -> None:
        """Reshape the sheet into the mode's developable surface through the two handles,
        as a shaped drag does: from the state the handle's drag started from, with both
        handles on their targets (the solver then cleans up)."""
        from paperpbd.errors import PaperpbdError
        from paperpbd.shaping import shape

        if self._base is None:
            self._base = self.sim.positions.copy()
        partner = g[0] if g[1] == vertex else g[1]
        targets = np.stack([self.sim.control.target_of(partner),
                            self.sim.control.target_of(vertex)])
        try:
            result = shape(self.mode, self.sim.sheet, self._base, partner, vertex,
                           targets=targets, reference=self.sim.positions)
        except PaperpbdError as exc:
            self._say(f"{self.mode}: {exc} (moved freely instead)")
            return
        self.sim.set_positions(result.positions)

    def grab_vertex(self, vertex: int) -> None:
        """Grab a vertex where it is now and give it a handle."""
        vertex = int(vertex)
        if vertex in self.sim.control.grabbed:
            self.selected = vertex
            return
        self.sim.grab([vertex])
        self.selected = vertex
        self._base = None
        if self.live:
            self._add_widget(vertex)
        self.redraw()
        self._say(f"grabbed vertex {vertex}")

    def pick(self, point) -> None:
        """Grab the sheet vertex nearest a picked 3D point."""
        if point is None:
            return
        d = np.linalg.norm(self.sim.positions - np.asarray(point, np.float64), axis=1)
        self.grab_vertex(int(np.argmin(d)))

    def release_selected(self) -> None:
        """Let go of the selected handle (the last moved or grabbed)."""
        v = self.selected
        if v is None or v not in self.sim.control.grabbed:
            g = self.sim.control.grabbed
            if len(g) == 0:
                self._say("nothing is grabbed")
                return
            v = int(g[-1])
        self.sim.release([v])
        widget = self.widgets.pop(v, None)
        if widget is not None:
            widget.Off()
        self.selected = None
        self._base = None
        self.sim.step()
        self.redraw()
        self._say(f"released vertex {v}")

    def cycle_mode(self) -> str:
        """Next shaping mode: free, cylinder, cone, free, ..."""
        i = self.modes.index(self.mode) if self.mode in self.modes else -1
        self.mode = self.modes[(i + 1) % len(self.modes)]
        self._base = None
        self._say(f"shaping mode: {self.mode}")
        return self.mode

    def set_fold(self, fraction: float, frames: int = KEY_FRAMES) -> float:
        """Fold every crease to ``fraction`` (clamped to [-1, 1]) of its pattern angle
        (``Simulator.set_row_target("crease", fraction * target)``), moving there over
        ``frames`` solver frames.  Returns the fraction (unchanged without creases)."""
        kind = self.sim.model.row("crease")
        if kind is None:
            self._say("this pattern has no creases to fold")
            return self.fold_fraction
        goal = float(np.clip(fraction, -1.0, 1.0))
        start = self.sim.control.row_target["crease"].copy()
        end = goal * kind.target
        frames = max(int(frames), 1)
        for f in range(1, frames + 1):
            self.sim.set_row_target("crease", start + (end - start) * (f / frames))
            self.sim.step()
            self.redraw()
        self.fold_fraction = goal
        self._say(f"fold {goal:.0%} (max strain {self.sim.max_strain():.3g})")
        return goal

    def set_zip(self, fraction: float, frames: int = KEY_FRAMES) -> float:
        """Zip every seam over its first ``fraction`` (clamped to [0, 1]) of length
        (``constraints.glue.zip_activation``; what the scene glued stays glued), over
        ``frames`` solver frames.  Returns the fraction (unchanged without seams)."""
        from paperpbd.constraints.glue import zip_activation

        kind = self.sim.model.row("glue")
        if kind is None:
            self._say("this pattern has no seams to zip")
            return self.zip_fraction
        if self._glued is None:
            self._glued = self.sim.control.row_scale["glue"].copy()
        goal = float(np.clip(fraction, 0.0, 1.0))
        start = self.zip_fraction
        frames = max(int(frames), 1)
        for f in range(1, frames + 1):
            w = start + (goal - start) * (f / frames)
            # zip_activation(0) glues each seam's first point: fully open is none at all
            on = zip_activation(kind, w) if w > 0 else np.zeros(len(kind))
            self.sim.set_row_scale("glue", np.maximum(self._glued, on))
            self.sim.step()
            self.redraw()
        self.zip_fraction = goal
        self._say(f"seams zipped {goal:.0%} (max strain {self.sim.max_strain():.3g})")
        return goal

    def save(self) -> Path:
        """Write the current state (positions, point data rest and uv)."""
        from paperpbd.pattern import write_mesh

        path = write_mesh(self.save_path, self.scene.pattern, self.sim.positions)
        self._say(f"saved {path} (max strain {self.sim.max_strain():.3g})")
        return path

    # ------------------------------------------------------------------ the window

    def _add_widget(self, vertex: int) -> None:
        radius = 2.0 * 0.012 * self.scene.pattern.size

        def moved(centre, v=vertex):
            self.move_handle(v, centre)

        self.widgets[vertex] = self.plotter.add_sphere_widget(
            moved, center=tuple(self.sim.positions[vertex]), radius=radius,
            color="orange", selected_color="red", interaction_event="always")

    def show(self) -> None:
        """Open the window, play the scene, then hand the sheet to the user (off-screen:
        everything but the hand-over, so that the set-up itself can be tested)."""
        p = self.plotter
        p.add_text(HELP, position="lower_left", font_size=10, color="black")
        self.status = p.add_text("playing the scene...", position="upper_left", font_size=10,
                                 color="black")
        p.add_key_event("m", self.cycle_mode)
        p.add_key_event("r", self.release_selected)
        p.add_key_event("s", self.save)
        p.add_key_event("h", lambda: self._say(HELP))
        for key in ("bracketright", "]"):  # the key's VTK symbol, or the bare character
            p.add_key_event(key, lambda: self.set_fold(self.fold_fraction + FOLD_STEP))
        for key in ("bracketleft", "["):
            p.add_key_event(key, lambda: self.set_fold(self.fold_fraction - FOLD_STEP))
        p.add_key_event("z", lambda: self.set_zip(self.zip_fraction + ZIP_STEP))
        p.add_key_event("x", lambda: self.set_zip(self.zip_fraction - ZIP_STEP))
        self.live = not self.off_screen
        p.show(title=f"paperpbd: {self.scene.source}", interactive_update=True,
               auto_close=False)
        self.play()
        if self.view.camera is None:
            # the camera followed the flat pattern while the scene played; the user now
            # works on the assembled sheet, so frame that
            from paperpbd.render.offscreen import camera_for

            self.sheet_view.set_camera(camera_for(self.sim.positions, self.view,
                                                  self.sheet_view.strain_on))
        for v in self.sim.control.grabbed:
            self._add_widget(int(v))
        self.redraw()
        p.enable_point_picking(lambda point: self.pick(point), show_message=False,
                               use_picker=True, show_point=False)
        self._say(f"scene done ({self.sim.frames} frames); mode {self.mode}; h: help")
        if not self.off_screen:
            p.iren.start()
            p.close()
