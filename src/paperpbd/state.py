"""State (positions) and Control (grabs, targets, animated constraint targets)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class State:
    """What a solver advances: the positions.

    Attributes:
        positions: (N, 3) float64 deformed vertex positions.
    """

    positions: np.ndarray

    def copy(self) -> State:
        return State(self.positions.copy())


@dataclass
class Control:
    """What the user drives, and the one record of it: the grabbed vertices (constraint
    points) with their targets, and what a scene animates on the row constraints.

    Attributes:
        grabbed: (G,) int64 sorted ids of the vertices held at targets.
        targets: (G, 3) float64 where each grabbed vertex is held, row-aligned with ``grabbed``.
        row_target: kind name -> (K,) float64 per-frame targets of that kind (a fold
            angle in radians); a kind missing here uses its model default.
        row_scale: kind name -> (K,) float64 weight scale of each constraint (0 = off,
            1 = on: a seam zips by switching its rows on in order); missing = all on.
        version: changes whenever the grab set or a row scale changes (solvers re-factor
            then); moving targets does not change it.
    """

    grabbed: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    targets: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    row_target: dict = field(default_factory=dict)
    row_scale: dict = field(default_factory=dict)
    version: int = 0

    def copy(self) -> Control:
        return Control(self.grabbed.copy(), self.targets.copy(),
                       {k: v.copy() for k, v in self.row_target.items()},
                       {k: v.copy() for k, v in self.row_scale.items()}, self.version)

    def target_of(self, vertex: int) -> np.ndarray:
        k = np.searchsorted(self.grabbed, vertex)
        if k >= len(self.grabbed) or self.grabbed[k] != vertex:
            raise KeyError(vertex)
        return self.targets[k]

    def grab(self, vertices, targets) -> None:
        vertices = np.asarray(vertices, dtype=np.int64).ravel()
        targets = np.asarray(targets, dtype=np.float64).reshape(-1, 3)
        keep = ~np.isin(self.grabbed, vertices)
        g = np.concatenate([self.grabbed[keep], vertices])
        t = np.concatenate([self.targets[keep], targets])
        order = np.argsort(g, kind="stable")
        self.grabbed, self.targets = g[order], t[order]
        self.version += 1

    def release(self, vertices=None) -> None:
        if vertices is None:
            self.grabbed = np.zeros(0, np.int64)
            self.targets = np.zeros((0, 3))
        else:
            keep = ~np.isin(self.grabbed, np.asarray(vertices, dtype=np.int64))
            self.grabbed, self.targets = self.grabbed[keep], self.targets[keep]
        self.version += 1

    def set_target(self, vertex: int, target) -> None:
        k = np.searchsorted(self.grabbed, vertex)
        if k >= len(self.grabbed) or self.grabbed[k] != vertex:
            raise KeyError(vertex)
        self.targets[k] = np.asarray(target, dtype=np.float64)

    def set_row_scale(self, kind: str, scale: np.ndarray) -> None:
        self.row_scale[kind] = np.ascontiguousarray(scale, dtype=np.float64)
        self.version += 1


def save_state(path, state: State, control: Control, rest: np.ndarray | None = None) -> None:
    """Write positions, grabs and targets to an .npz file atomically (the pattern's rest
    coordinates go along so that loading can check the state belongs to the same sheet)."""
    from paperpbd.pattern.io import atomic_write

    arrays = {"positions": state.positions, "grabbed": control.grabbed,
              "targets": control.targets}
    if rest is not None:
        arrays["rest"] = np.asarray(rest)

    def write(tmp):
        with open(tmp, "wb") as f:
            np.savez(f, **arrays)

    atomic_write(path, write)


def load_state(path, rest: np.ndarray | None = None) -> tuple[State, Control]:
    """Read a state saved by ``save_state``; with ``rest``, check it is the same sheet."""
    from pathlib import Path

    from paperpbd.errors import PaperpbdError

    path = Path(path)
    if not path.exists():
        raise PaperpbdError(f"{path}: no such state file")
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {k: data[k] for k in data.files}
    except Exception as exc:  # noqa: BLE001 - any failure means it is not a state file
        raise PaperpbdError(f"{path}: not a paperpbd state file ({exc})") from None
    missing = {"positions", "grabbed", "targets"} - set(arrays)
    if missing:
        raise PaperpbdError(f"{path}: not a paperpbd state file (missing {sorted(missing)})")
    if rest is not None and ("rest" not in arrays or arrays["rest"].shape != np.shape(rest)
                             or not np.array_equal(arrays["rest"], rest)):
        raise PaperpbdError(f"{path}: the state belongs to a different pattern")
    return (State(arrays["positions"].astype(np.float64)),
            Control(arrays["grabbed"].astype(np.int64), arrays["targets"].astype(np.float64)))
