"""runtime.Turns: an instance's sessions compute in the order they asked, `slots` at a time."""

from __future__ import annotations

import threading
import time

from services.platform.runtime import Turns


def test_waiters_get_their_turn_in_the_order_they_asked():
    turns, order, holders, most = Turns(1), [], [0], [0]
    turns.__enter__()  # held, so the others queue up
    threads = []
    for i in range(5):
        def take(i=i):
            with turns:
                holders[0] += 1
                most[0] = max(most[0], holders[0])
                time.sleep(0.005)  # room for another to come in, were the turns not exclusive
                order.append(i)
                holders[0] -= 1
        threads.append(threading.Thread(target=take))
        threads[-1].start()
        time.sleep(0.02)  # each asks after the one before
    turns.__exit__(None, None, None)
    for t in threads:
        t.join(2.0)
    assert order == [0, 1, 2, 3, 4]
    assert most == [1]


def test_two_slots_let_two_compute_at_once():
    turns, both = Turns(2), threading.Barrier(2, timeout=2.0)

    def take():
        with turns:
            both.wait()  # only returns once two hold a turn together

    threads = [threading.Thread(target=take) for _ in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(3.0)
    assert not both.broken
