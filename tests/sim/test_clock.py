import threading

import pytest

from ihmkit.errors import ConfigurationError
from ihmkit.sim import SimClock


def test_sim_clock_advances_and_notifies():
    clock = SimClock(1.0)
    seen = []
    clock.subscribe(lambda a, b: seen.append((a, b)))
    assert clock() == 1.0
    clock.sleep(0.25)
    clock.sleep(-1.0)  # no wait
    clock.advance(0.0)  # nothing to tell
    assert clock.now == 1.25
    assert seen == [(1.0, 1.25)]
    with pytest.raises(ConfigurationError):
        clock.advance(-0.1)


def test_sim_clock_refuses_reentrant_advance():
    clock = SimClock()
    clock.subscribe(lambda a, b: clock.advance(1.0))
    with pytest.raises(ConfigurationError, match="listener"):
        clock.advance(0.1)


def test_advance_to_moves_to_an_absolute_time_and_never_back():
    clock = SimClock(2.0)
    seen = []
    clock.subscribe(lambda a, b: seen.append((a, b)))
    clock.advance_to(2.5)
    clock.advance_to(2.5)  # the present: nothing to tell
    assert clock() == 2.5 and seen == [(2.0, 2.5)]
    with pytest.raises(ConfigurationError, match="never goes backwards"):
        clock.advance_to(1.0)
    with pytest.raises(ConfigurationError):
        clock.advance_to(float("nan"))


def test_another_thread_reads_the_time_the_test_sets():
    """Emulators run in a thread and read the test's clock."""
    clock = SimClock()
    read = []
    clock.advance_to(3.0)
    t = threading.Thread(target=lambda: read.append(clock()))
    t.start()
    t.join()
    assert read == [3.0]
