"""Alias of :mod:`ihmkit.hw.dynamixel.cli` (``ihmkit hw scan`` and ``ihmkit hw doctor``).

The ``ihmkit`` command line registers the servo tools from here; they live in
:mod:`ihmkit.hw.dynamixel.cli`.
"""

from ihmkit.hw.dynamixel.cli import DOCTOR_BAUDS, register, run_doctor, run_scan

__all__ = ["register", "run_scan", "run_doctor", "DOCTOR_BAUDS"]
