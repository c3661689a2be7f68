"""The shared low layer: geometry, topology, numba settings, atomic files.

Imports nothing else of paperpbd (but ``paperpbd.errors``), so every layer above may
use it.  See docs/architecture.md for the layer order.
"""
