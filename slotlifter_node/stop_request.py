"""Graceful stop on SIGINT/SIGTERM for long loops (training, bag replay).

A KeyboardInterrupt can land anywhere - inside a checkpoint write or a bag segment's close - and
leave a half-written file. Inside `StopRequest` the signal only sets a flag that the loop checks
at a safe point; a second SIGINT still interrupts at once.
"""

from __future__ import annotations

import signal
import threading


class StopRequest:
    """`with StopRequest("saving a checkpoint after this step") as stop: ... if stop.requested: ...`"""

    def __init__(self, what_happens: str) -> None:
        self.what_happens = what_happens
        self.signum: int | None = None

    @property
    def requested(self) -> bool:
        return self.signum is not None

    def __enter__(self) -> "StopRequest":
        # Python delivers signals to the main thread only; elsewhere the loop just runs to its end
        on_main = threading.current_thread() is threading.main_thread()
        self.previous = {signum: signal.signal(signum, self._handle) for signum in (signal.SIGINT, signal.SIGTERM)} if on_main else {}
        return self

    def __exit__(self, *exc_info) -> None:
        for signum, handler in self.previous.items():
            signal.signal(signum, handler)

    def _handle(self, signum, frame) -> None:
        if self.requested and signum == signal.SIGINT:
            raise KeyboardInterrupt
        self.signum = signum
        print(f"\n{signal.Signals(signum).name}: {self.what_happens}, then stopping", flush=True)
