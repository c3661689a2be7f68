"""Constraint kinds as data: each kind is frozen arrays plus one numba residual.

Stretch edges and bend links (constraints/links.py) have their own fast kernels;
every other kind (creases, glue, ...) supplies a residual function and uses the
generic row kernels of constraints/rows.py.  docs/architecture.md shows how to add one.
"""
