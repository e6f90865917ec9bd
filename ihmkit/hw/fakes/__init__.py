"""Fast in-memory fakes of the hardware interfaces, for tests and simulation.

Each fake implements its protocol of :mod:`ihmkit.hw.interfaces` exactly, in SI units,
and can be told to fail through its :attr:`faults` (a
:class:`~ihmkit.hw.fakes._faults.FaultInjector`) or the shortcut methods:

* ``fail_next(n, exc=CommTimeoutError)`` - the next ``n`` operations raise (dropped
  replies); ``corrupt_next(n)`` - they raise :class:`~ihmkit.errors.ChecksumError`;
* ``disconnect()`` / ``reconnect()`` - :class:`~ihmkit.errors.DisconnectedError` on
  every call in between;
* :meth:`FakeServoBus.set_hardware_error` - a servo's Hardware Error Status bit, raising
  :class:`~ihmkit.errors.ServoHardwareError` until :meth:`FakeServoBus.reboot`;
* :meth:`FakePoseSource.go_stale` - the camera stops updating.

A fault is raised before any state is touched: a failed read never returns a value and
a failed write changes nothing. Once the fault clears the same object works again.

Time: the fakes move only when told to, by :meth:`step` (``dt`` in s) or, when built
with a ``clock``, lazily up to ``clock()`` at each call. Use one or the other, not both.
:class:`ihmkit.sim.SimulatedHand` steps them together with a plant.
"""

from ihmkit.hw.fakes._board import FakeFrictionBoard, FakeGripper
from ihmkit.hw.fakes._pose import FakePoseSource
from ihmkit.hw.fakes._servo import FakeMotor, FakeServoBus

__all__ = [
    "FakeMotor",
    "FakeServoBus",
    "FakeFrictionBoard",
    "FakeGripper",
    "FakePoseSource",
]
