"""A bound on password guessing: failed sign-ins counted per user name and per client address.

Each key (a name, an address) may fail ``max_failures`` times within ``window_s``; after that
every sign-in with it, right password or not, is refused with 429 and ``Retry-After`` until the
window that started with its first failure ends. The check comes before the password is
verified, so a refused guess costs no argon2 work either. A success clears the name's count
(not the address's: one right password must not reset a guesser working through many names).

Memory is bounded: at most ``max_keys`` keys are remembered, the least recently failed ones
forgotten first. The counts live in each HTTP process, so with N processes (``ddfs serve
--workers N``) a guesser gets at most N times the budget; still a bound, with nothing written
to the database by a flood of wrong passwords.
"""

from __future__ import annotations

import math
import threading
import time
from collections import OrderedDict
from typing import Callable

from ddfs.services.errors import ServiceError


class TooManySignIns(ServiceError):
    status = 429
    title = "Too many sign-in attempts"


class SignInLimiter:
    def __init__(self, *, max_failures_per_name: int, max_failures_per_address: int, window_s: float,
                 max_keys: int = 10_000, clock: Callable[[], float] = time.monotonic):
        self.limits = {"name": max_failures_per_name, "address": max_failures_per_address}
        self.window_s, self.max_keys, self.clock = window_s, max_keys, clock
        self._failures: OrderedDict[tuple[str, str], tuple[float, int]] = OrderedDict()  # key -> (window start, count)
        self._lock = threading.Lock()

    @staticmethod
    def _keys(name: str, address: str) -> list[tuple[str, str]]:
        return [("name", name.strip().lower()), ("address", address)]

    def _live(self, key: tuple[str, str], now: float) -> tuple[float, int] | None:
        entry = self._failures.get(key)
        if entry is not None and now - entry[0] >= self.window_s:
            del self._failures[key]
            return None
        return entry

    def check(self, *, name: str, address: str) -> None:
        """Raise :class:`TooManySignIns` if the name or the address has used up its failures."""
        now = self.clock()
        with self._lock:
            for key in self._keys(name, address):
                entry = self._live(key, now)
                if entry is not None and entry[1] >= self.limits[key[0]]:
                    wait_s = max(1, math.ceil(entry[0] + self.window_s - now))
                    raise TooManySignIns(
                        f"{entry[1]} failed sign-ins for this {'user name' if key[0] == 'name' else 'client address'} "
                        f"within {self.window_s / 60:g} min; try again in {wait_s} s",
                        headers={"Retry-After": str(wait_s)})

    def failed(self, *, name: str, address: str) -> None:
        now = self.clock()
        with self._lock:
            for key in self._keys(name, address):
                entry = self._live(key, now)
                self._failures[key] = (now, 1) if entry is None else (entry[0], entry[1] + 1)
                self._failures.move_to_end(key)
            while len(self._failures) > self.max_keys:
                self._failures.popitem(last=False)

    def succeeded(self, *, name: str) -> None:
        with self._lock:
            self._failures.pop(self._keys(name, "")[0], None)

    def __len__(self) -> int:
        return len(self._failures)
