"""Seconds numba has spent compiling in this process (not loading from its cache), and a hook
called at the first compile: the command line says once that it is compiling (a minute or two
after an install or an upgrade), and `uavland run` reports the compile time apart from the
run's.

numba announces every compile that is not a cache load with a ``"numba:compile"`` event
(``numba.core.event``); a C callback compiles when it is defined, without one, so
:func:`uavland.compiled.jit.cfunc` reports its cache misses here itself. Only outermost
compiles are timed: a kernel's compile compiles the kernels it calls inside it. This module
imports numba only in :meth:`CompileClock.listen` (called by ``compiled/jit.py``), so the
command line uses it at no cost.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager

__all__ = ["CLOCK", "CompileClock"]


class CompileClock:
    """Outermost compile time (``seconds``) and count (``compiles``) since the process began.

    numba compiles under one lock per process, so compiles do not overlap: one depth counter
    (kept under a lock of its own, for C callbacks defined on other threads) is enough.
    """

    def __init__(self) -> None:
        self.seconds = 0.0
        self.compiles = 0
        self._depth = 0
        self._started = 0.0
        self._compiling = False
        self._hooks: list[Callable[[], None]] = []
        self._listening = False
        self._lock = threading.Lock()

    def enter(self) -> None:
        """A compile or a cache load begins (only a compile counts: see :meth:`compiled`)."""
        with self._lock:
            if self._depth == 0:
                self._started = time.perf_counter()
                self._compiling = False
            self._depth += 1

    def compiled(self) -> None:
        """What began at the matching :meth:`enter` compiles (not a cache load)."""
        with self._lock:
            self.compiles += 1
            self._compiling = True
            hooks, self._hooks = self._hooks, []
        for hook in hooks:
            hook()

    def leave(self) -> None:
        """The matching :meth:`enter` is done; the outermost one adds its time if it compiled."""
        with self._lock:
            self._depth -= 1
            if self._depth == 0 and self._compiling:
                self.seconds += time.perf_counter() - self._started

    @contextmanager
    def on_first_compile(self, hook: Callable[[], None]) -> Iterator[None]:
        """Call ``hook()`` once, at the first compile inside the block (if any)."""
        with self._lock:
            self._hooks.append(hook)
        try:
            yield
        finally:
            with self._lock:
                if hook in self._hooks:
                    self._hooks.remove(hook)

    def listen(self) -> None:
        """Follow numba's compile events from now on (once per process)."""
        if self._listening:
            return
        from numba.core import event

        clock = self

        class _Listener(event.Listener):
            def on_start(self, event):
                clock.enter()
                clock.compiled()

            def on_end(self, event):
                clock.leave()

        event.register("numba:compile", _Listener())
        self._listening = True


CLOCK = CompileClock()
