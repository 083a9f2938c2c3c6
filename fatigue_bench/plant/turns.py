"""The turning points of the contact force, sample by sample (compiled).

The specimen ages by the load cycles its contact force makes (:mod:`.specimen`): each
contact's start, the force's turning points within it and its release. A swing smaller
than the hysteresis ``h`` is no turning point (the load loop's ripple of a few newtons
is not a load cycle); a contact that ends while the force still rises gives its last
peak at the release.
"""

from __future__ import annotations

from numba import njit

#: the events, in ``kinds``
START, TURN, RELEASE = 0, 1, 2
#: the state carried between calls: in contact (0/1), rising (0/1), the candidate extreme
IN_CONTACT, RISING, CANDIDATE = 0, 1, 2
STATE_SIZE = 3


@njit(cache=True)
def turns(f, state, h, values, kinds) -> int:
    """The events of the samples ``f`` into ``values`` / ``kinds`` (room for ``2 len(f)``);
    how many. ``state`` carries over from the samples before."""
    n = 0
    for x in f:
        if x > 0.0:
            if state[IN_CONTACT] == 0.0:
                state[IN_CONTACT], state[RISING], state[CANDIDATE] = 1.0, 1.0, x
                kinds[n] = START
                n += 1
            elif state[RISING] == 1.0:
                if x > state[CANDIDATE]:
                    state[CANDIDATE] = x
                elif x < state[CANDIDATE] - h:
                    kinds[n], values[n] = TURN, state[CANDIDATE]
                    n += 1
                    state[RISING], state[CANDIDATE] = 0.0, x
            elif x < state[CANDIDATE]:
                state[CANDIDATE] = x
            elif x > state[CANDIDATE] + h:
                kinds[n], values[n] = TURN, state[CANDIDATE]
                n += 1
                state[RISING], state[CANDIDATE] = 1.0, x
        elif state[IN_CONTACT] == 1.0:
            if state[RISING] == 1.0:  # released while rising: its last peak
                kinds[n], values[n] = TURN, state[CANDIDATE]
                n += 1
            kinds[n] = RELEASE
            n += 1
            state[IN_CONTACT] = 0.0
    return n
