"""argparse ``type=`` functions for numeric options: a bad value is one line, exit 2."""

from __future__ import annotations

import argparse
import math


def _number(kind, text: str, lo: float, strict: bool, what: str):
    try:
        value = kind(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}") from None
    if not math.isfinite(value) or value < lo or (strict and value == lo):
        raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}")
    return value


def positive_int(text: str) -> int:
    """An integer >= 1 (iterations, frames, every K-th frame, sizes in pixels)."""
    return _number(int, text, 1, False, "a whole number >= 1")


def count(text: str) -> int:
    """An integer >= 0."""
    return _number(int, text, 0, False, "a whole number >= 0")


def positive_float(text: str) -> float:
    """A finite number > 0 (tolerances, widths, spacings, frame rates)."""
    return _number(float, text, 0.0, True, "a number > 0")


def nonnegative_float(text: str) -> float:
    """A finite number >= 0 (colour distances)."""
    return _number(float, text, 0.0, False, "a number >= 0")


class OneLineParser(argparse.ArgumentParser):
    """An ArgumentParser whose usage errors are one line on stderr, exit status 2 (the
    same as every other error a user can cause), instead of the usage block and a line."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")
