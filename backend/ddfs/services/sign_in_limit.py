"""A bound on password guessing that a stranger cannot turn against an account.

Failed sign-ins are counted per (user name, client address): the first ``free_failures`` of
a pair cost nothing, then each further attempt of that pair must wait, 1 s after the next
failure and twice as long after each one after it, up to the window (429 with
``Retry-After`` meanwhile, right password or not). A success clears the pair. Each client
address may also fail ``max_failures_per_address`` times within the window, whatever names
it tries, before every sign-in from it is refused until that window ends.

So a guesser at one address gets ``free_failures`` tries at a name and then slows down
exponentially, and at most the address's budget over all names; the account's owner, at
another address, signs in as ever. (Counting failures per name alone, as before, let anyone
lock any account, admin included, for the whole window with ten wrong passwords.) What is
given up: a guesser spread over many addresses is slowed per address, not per account; the
password hashing (argon2id) is what bounds that.

The checks come before the password is verified, so a refused attempt costs no argon2 work.
Memory is bounded: at most ``max_keys`` keys are remembered, the least recently failed
forgotten first. The counts live in each HTTP process, so with N processes (``ddfs serve
--workers N``) a guesser gets at most N times the budget; nothing is written to the database
by a flood of wrong passwords.
"""

from __future__ import annotations

import math
import threading
import time
from collections import OrderedDict
from typing import Callable

from ddfs.services.errors import ServiceError

#: The first wait once a (name, address) pair has used its free failures, s; it doubles with
#: each further failure.
FIRST_BACKOFF_S = 1.0


class TooManySignIns(ServiceError):
    status = 429
    title = "Too many sign-in attempts"


class SignInLimiter:
    def __init__(self, *, free_failures: int, max_failures_per_address: int, window_s: float, max_keys: int = 10_000,
                 clock: Callable[[], float] = time.monotonic):
        self.free_failures, self.max_failures_per_address = free_failures, max_failures_per_address
        self.window_s, self.max_keys, self.clock = window_s, max_keys, clock
        # ("pair", name, address) -> (last failure, count); ("address", address) -> (window start, count)
        self._failures: OrderedDict[tuple[str, ...], tuple[float, int]] = OrderedDict()
        self._lock = threading.Lock()

    @staticmethod
    def _pair(name: str, address: str) -> tuple[str, str, str]:
        return ("pair", name.strip().lower(), address)

    def backoff_s(self, failures: int) -> float:
        """How long a pair with ``failures`` failed sign-ins waits before its next attempt."""
        if failures < self.free_failures:
            return 0.0
        return min(FIRST_BACKOFF_S * 2.0 ** (failures - self.free_failures), self.window_s)

    def _live(self, key: tuple[str, ...], now: float) -> tuple[float, int] | None:
        entry = self._failures.get(key)
        if entry is not None and now - entry[0] >= self.window_s:
            del self._failures[key]
            return None
        return entry

    def check(self, *, name: str, address: str) -> None:
        """Raise :class:`TooManySignIns` if this address used up its failures, or this name
        from this address must still wait."""
        now = self.clock()
        with self._lock:
            entry = self._live(("address", address), now)
            if entry is not None and entry[1] >= self.max_failures_per_address:
                wait_s = max(1, math.ceil(entry[0] + self.window_s - now))
                raise TooManySignIns(f"{entry[1]} failed sign-ins from this client address within {self.window_s / 60:g} min; "
                                     f"try again in {wait_s} s", headers={"Retry-After": str(wait_s)})
            entry = self._live(self._pair(name, address), now)
            if entry is not None and now < entry[0] + self.backoff_s(entry[1]):
                wait_s = max(1, math.ceil(entry[0] + self.backoff_s(entry[1]) - now))
                raise TooManySignIns(f"{entry[1]} failed sign-ins for this user name from this address; try again in {wait_s} s "
                                     "(each further failure doubles the wait)", headers={"Retry-After": str(wait_s)})

    def failed(self, *, name: str, address: str) -> None:
        now = self.clock()
        with self._lock:
            pair = self._pair(name, address)
            entry = self._live(pair, now)
            self._failures[pair] = (now, 1 if entry is None else entry[1] + 1)
            self._failures.move_to_end(pair)
            entry = self._live(("address", address), now)
            self._failures[("address", address)] = (now, 1) if entry is None else (entry[0], entry[1] + 1)
            self._failures.move_to_end(("address", address))
            while len(self._failures) > self.max_keys:
                self._failures.popitem(last=False)

    def succeeded(self, *, name: str, address: str) -> None:
        """A right password clears its pair (not the address's count: one right password must
        not reset a guesser working through many names)."""
        with self._lock:
            self._failures.pop(self._pair(name, address), None)

    def __len__(self) -> int:
        return len(self._failures)
