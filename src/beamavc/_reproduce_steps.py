"""Reproduction steps that need the FRF, control, simulation and studies layers."""

from __future__ import annotations

STEPS: list = []
