"""The receiver in a process of its own: packets are read, checked and assembled beside the
pipeline, not under its GIL; each complete scan comes back over shared memory.

A Python receiving thread needs the GIL for every datagram, and while the pipeline computes it
gets it only every `sys.getswitchinterval()` (5 ms): at 1,500 VLP-16 packets/s it falls behind
and reads each scan's last packet late (the kernel's receive stamps show it). In a child
process the receiver keeps up whatever the pipeline does; the parent's bridge thread wakes once
per scan. Same `Receiver` and assemblers as the thread (`receiver.py`), same counters.
"""

from __future__ import annotations

import contextlib
import logging
import os
import threading
import time
from dataclasses import replace
from typing import Any

import numpy as np

from octonav.runs.live.handoff import LatestSlot
from octonav.runs.live.receiver import Receiver, Scan

log = logging.getLogger(__name__)

HEARTBEAT_S = 0.05  # counters (malformed datagrams, ...) are sent this often without scans
READY_S = 120.0  # longest start of the child (imports on a busy machine)
PR_SET_PDEATHSIG = 1  # prctl(2): the signal a child gets when its parent dies
COUNTERS = ("malformed", "scans", "partials_dropped", "scans_dropped", "packets")


def _portable(settings: Any) -> Any:
    """Settings the child can rebuild (a loaded calibration does not pickle; its path does)."""
    from octonav.sources.velodyne import VelodyneSettings

    if isinstance(settings, VelodyneSettings):
        return ("velodyne", settings.model, settings.calibration, settings.min_range)
    return ("other", settings)


def _rebuild(portable: Any) -> Any:
    from octonav.sources.velodyne import VelodyneSettings

    if portable[0] == "velodyne":
        _, model, calibration, min_range = portable
        return VelodyneSettings(model=model, calibration=calibration, min_range=min_range)
    return portable[1]


class _Forward:
    """The child's `LatestSlot` stand-in: each scan's points into shared memory, a note to the
    parent; the counters with it, and on a heartbeat."""

    def __init__(self, conn: Any, receiver: Receiver | None = None) -> None:
        self.conn = conn
        self.receiver = receiver
        self.blocks: list[Any] = []  # a ring of two: the parent copies one while we fill the other
        self.turn = 0
        self.sent = 0.0

    def counters(self) -> dict[str, Any]:
        receiver = self.receiver
        if receiver is None:
            return {}
        assembler = receiver.assembler
        out = {name: getattr(assembler, name, 0) for name in COUNTERS}
        out.update(datagrams=receiver.datagrams, last_complete=receiver.last_complete)
        return out

    def _block(self, size: int) -> Any:
        from multiprocessing import shared_memory

        while len(self.blocks) < 2:
            self.blocks.append(None)
        self.turn = 1 - self.turn
        block = self.blocks[self.turn]
        if block is None or block.size < size:
            if block is not None:
                block.close()
                block.unlink()
            block = shared_memory.SharedMemory(create=True, size=size + size // 2)
            self.blocks[self.turn] = block
        return block

    def put(self, scan: Scan) -> bool:
        points = np.ascontiguousarray(scan.points, dtype=np.float32)
        block = self._block(max(points.nbytes, 4))
        np.ndarray(points.shape, dtype=np.float32, buffer=block.buf)[:] = points
        note = replace(scan, points=np.zeros((0, points.shape[1]), np.float32))
        self.conn.send(("scan", note, block.name, points.shape, self.counters()))
        self.sent = time.monotonic()
        return False

    def heartbeat(self) -> None:
        if time.monotonic() - self.sent >= HEARTBEAT_S:
            self.conn.send(("counters", self.counters()))
            self.sent = time.monotonic()

    def close(self) -> None:
        for block in self.blocks:
            if block is not None:
                block.close()
                block.unlink()


class _ChildReceiver(Receiver):
    """`Receiver` that also sends the counters while no scan comes (malformed floods)."""

    forward: _Forward

    def _offer(self, scan: Scan | None) -> None:
        super()._offer(scan)
        self.forward.heartbeat()


def die_with_parent(parent: int) -> None:
    """End this child when the process that made it dies, even by SIGKILL (no orphan keeps
    the port): Linux's parent-death signal, and a check that the parent is not gone already."""
    import ctypes
    import signal
    import sys

    if sys.platform.startswith("linux"):
        with contextlib.suppress(OSError, AttributeError):
            ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, int(signal.SIGKILL))
    if os.getppid() != parent:  # it died before the signal was armed
        os._exit(1)


def _serve(portable: Any, gap_s: float, conn: Any, stop: Any, parent: int | None = None) -> None:
    """The child: imports at once, then waits for the bound socket (and the run's priority),
    receives until `stop` is set, sends the final counters and ends."""
    import socket

    from octonav.runs.live.ouster_assembler import make_assembler
    from octonav.runs.live.receiver import IDLE_FLUSH_S
    from octonav.runs.live.scheduling import take

    if parent is not None:
        die_with_parent(parent)
    from multiprocessing.reduction import recv_handle

    try:  # the parent binds the socket when its run starts: it comes over the pipe
        conn.send(("imported",))  # the parent binds only now: a bound port is read at once
        fd = recv_handle(conn)
        granted = conn.recv()
    except (EOFError, OSError):  # the run never started (a port in use, an error)
        return
    take(granted)  # the receiver of a real-time run is real-time too
    sock = socket.socket(fileno=fd)
    # The descriptor came over without its Python timeout (it is non-blocking): set it again.
    sock.settimeout(IDLE_FLUSH_S)
    forward = _Forward(conn)
    error = None
    try:
        assembler = make_assembler(_rebuild(portable), gap_s=gap_s)
        receiver = _ChildReceiver(sock, assembler, forward, stop)  # type: ignore[arg-type]
        receiver.forward = forward
        forward.receiver = receiver
        conn.send(("ready", receiver.stamped))
        receiver.run()  # in this thread: nothing else runs here
        if receiver.error is not None:
            error = f"{type(receiver.error).__name__}: {receiver.error}"
    except BaseException as exc:  # reported to the parent, which raises it as a LiveError
        error = f"{type(exc).__name__}: {exc}"
    try:
        conn.send(("end", forward.counters(), error))
    except (BrokenPipeError, OSError):
        pass
    # The parent may still be copying the last scan: it unlinks nothing; give it a moment.
    time.sleep(0.2)
    forward.close()
    sock.close()


class _Counters:
    """The parent's view of the child assembler's counters (what the runner reads)."""

    def __init__(self) -> None:
        self.malformed = 0
        self.scans = 0
        self.partials_dropped = 0
        self.scans_dropped = 0
        self.packets = 0


class ProcessReceiver:
    """`Receiver`'s interface (start, join, error, last_complete, datagrams, assembler counters)
    over a child process; scans land in `slot` as the thread's do.

    The child is spawned when this is made (`LiveRun.__init__`: its interpreter start and
    imports, ~1.5 s here, overlap the pipeline's), and gets the bound socket in `start`.
    """

    def __init__(self, settings: Any, *, gap_s: float) -> None:
        import multiprocessing

        context = multiprocessing.get_context("spawn")  # no fork of a threaded process
        self.conn, child = context.Pipe(duplex=True)  # duplex: a Unix socket, it passes fds
        self._child_stop = context.Event()
        self.process = context.Process(
            target=_serve, args=(_portable(settings), gap_s, child, self._child_stop, os.getpid()),
            daemon=True, name="octonav-live-receiver",
        )  # fmt: skip
        self.process.start()
        child.close()
        self.slot: LatestSlot[Scan] = LatestSlot()
        self.stop = threading.Event()
        self.assembler = _Counters()
        self.datagrams = 0
        self.last_complete: float | None = None
        self.error: BaseException | None = None
        self.stamped = False
        self._blocks: dict[str, Any] = {}
        self._bridge = threading.Thread(target=self._relay, name="octonav-live-bridge",
                                        daemon=True)  # fmt: skip

    def wait_imported(self) -> None:
        """Wait until the child has started and imported what it needs (the run binds its
        socket after this: packets are read from the moment the port is bound)."""
        if not self.conn.poll(READY_S):
            self.process.kill()
            raise RuntimeError(f"live receiver process did not start within {READY_S:g} s")
        message = self.conn.recv()
        if message[0] != "imported":
            raise RuntimeError(f"live receiver process: unexpected first message {message[0]!r}")

    def attach(
        self, sock: Any, slot: LatestSlot[Scan], stop: threading.Event, granted: str = "normal"
    ) -> None:
        """The run's bound socket, hand-off slot, stop event and priority (`start` sends them)."""
        self.sock, self.slot, self.stop, self.granted = sock, slot, stop, granted

    def start(self) -> None:
        """Hand the socket to the child, wait until it listens (its imports), start the bridge."""
        from multiprocessing.reduction import send_handle

        send_handle(self.conn, self.sock.fileno(), self.process.pid)
        self.conn.send(self.granted)
        if not self.conn.poll(READY_S):
            self.process.kill()
            raise RuntimeError(f"live receiver process did not start within {READY_S:g} s")
        message = self.conn.recv()
        if message[0] == "end":  # it failed before listening
            self._counters(message[1])
            raise RuntimeError(f"live receiver process failed: {message[2]}")
        self.stamped = bool(message[1])
        self._bridge.start()

    def close(self) -> None:
        """End a child that was never started (the run failed before it)."""
        if self.process.is_alive():
            self.process.kill()
            self.process.join(1.0)
        self.conn.close()

    def _counters(self, counters: dict[str, Any]) -> None:
        for name in COUNTERS:
            if name in counters:
                setattr(self.assembler, name, counters[name])
        self.datagrams = counters.get("datagrams", self.datagrams)
        self.last_complete = counters.get("last_complete", self.last_complete)

    def _points(self, name: str, shape: tuple[int, ...]) -> np.ndarray:
        from multiprocessing import shared_memory

        if name not in self._blocks:
            self._blocks[name] = shared_memory.SharedMemory(name=name)
        block = self._blocks[name]
        return np.ndarray(shape, dtype=np.float32, buffer=block.buf).copy()

    def _relay(self) -> None:
        try:
            while True:
                try:
                    message = self.conn.recv()
                except (EOFError, OSError):
                    if not self.stop.is_set():
                        self.error = RuntimeError("the receiver process ended")
                    return
                kind = message[0]
                if kind == "scan":
                    _, note, name, shape, counters = message
                    scan = replace(note, points=self._points(name, shape))
                    self._counters(counters)
                    self.slot.put(scan)
                elif kind == "counters":
                    self._counters(message[1])
                elif kind == "end":
                    self._counters(message[1])
                    if message[2] is not None and not self.stop.is_set():
                        self.error = RuntimeError(message[2])
                    return
        finally:
            for block in self._blocks.values():
                block.close()

    def join(self, timeout: float | None = None) -> None:
        """Stop the child (the run's stop event is set first) and take its last counters."""
        self._child_stop.set()
        self.process.join(timeout)
        if self.process.is_alive():
            self.process.kill()
            self.process.join(1.0)
        if self._bridge.is_alive():
            self._bridge.join(timeout)
        self.conn.close()
