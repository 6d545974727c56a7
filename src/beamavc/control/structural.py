"""Structural stability (section 3.2, eq. 21-22) and internal stability."""

from __future__ import annotations


def eq22_controller_system(controller, ctx):  # pragma: no cover - filled in below
    raise NotImplementedError("the eq. 22 controller realisation is not available yet")
