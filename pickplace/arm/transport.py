"""pyserial transport: a device path, `socket://`, `loop://` or `spy://`, with a byte log.

Every chunk written or read is logged with a wall-clock timestamp, so a stopped job can be
replayed byte by byte. Reads are polled in short slices so that any wait has a hard deadline.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import IO

import serial

PARITY = {"none": serial.PARITY_NONE, "even": serial.PARITY_EVEN, "odd": serial.PARITY_ODD,
          "N": serial.PARITY_NONE, "E": serial.PARITY_EVEN, "O": serial.PARITY_ODD}


class Disconnected(IOError):
    """The port went away (EOF, device removed, peer closed)."""


def open_port(url: str, baud: int, parity: str, timeout: float = 0.05):
    """A pyserial port for a device path or URL, 8 data bits, 1 stop bit, no flow control;
    `baud` and `parity` are the arm config's (no default here: a wrong one garbles every byte).
    `timeout` is a read's polling slice, not a setting: every wait has its own deadline."""
    if parity not in PARITY:
        raise ValueError(f"parity={parity!r}: choose none, even or odd")
    try:
        return serial.serial_for_url(
            url, baudrate=int(baud), parity=PARITY[parity], bytesize=8, stopbits=1,
            timeout=timeout, write_timeout=2.0, xonxoff=False, rtscts=False, dsrdtr=False,
        )
    except (serial.SerialException, ValueError, OSError) as e:
        raise Disconnected(f"cannot open {url}: {e}") from None


class Link:
    """Lines over a port, with a timestamped byte log; raises Disconnected, never hangs."""

    def __init__(self, port, log: str | Path | None = None):
        self.port = port
        self.buf = b""
        self.log: IO[str] | None = None
        self.lock = threading.RLock()  # an abort writes from another thread than the job's
        # Set by `interrupt` (an abort from another thread): a wait for a reply ends at once
        self.interrupted = threading.Event()
        if log:
            Path(log).parent.mkdir(parents=True, exist_ok=True)
            self.log = open(log, "a")  # closed in close()

    def _note(self, way: str, data: bytes) -> None:
        with self.lock:
            if self.log and data:
                self.log.write(f"{time.time():.6f} {way} {data.hex(' ')}  {data!r}\n")
                self.log.flush()

    def write(self, data: bytes, stop: bool = False) -> None:
        """Send `data`; once interrupted, only a `stop` (the protocol's abort) goes out: a
        command the job's thread was about to send after an Abort is refused, not sent."""
        with self.lock:  # one writer at a time: an abort's bytes never split a command's
            if self.interrupted.is_set() and not stop:
                raise Disconnected("interrupted: the operator aborted; not sent")
            try:
                self.port.write(data)
                self.port.flush()
            except (serial.SerialException, OSError, TypeError, AttributeError) as e:
                # TypeError / AttributeError: pyserial's answer once the port has been closed
                raise Disconnected(f"write failed: {e}") from None
            self._note("TX", data)

    def _fill(self) -> None:
        try:
            n = max(1, self.port.in_waiting)
            data = self.port.read(n)
        except (serial.SerialException, OSError, TypeError) as e:
            raise Disconnected(f"read failed: {e}") from None
        self._note("RX", data)
        self.buf += data

    def _cut(self, partial: Callable[[bytes], int] | None) -> bytes | None:
        k = partial(self.buf) if partial is not None and self.buf else 0
        if k:  # a prompt printed without a line end, possibly glued to what follows
            line, self.buf = self.buf[:k], self.buf[k:]
            return line
        for i, c in enumerate(self.buf):
            if c in (10, 13):
                line, self.buf = self.buf[:i], self.buf[i + 1 :]
                return line
        return None

    def read_line(self, deadline: float, partial: Callable[[bytes], int] | None = None):
        """The next line (without its end) by `deadline` (time.monotonic), else None.

        CR, LF and CRLF all end a line; `partial(buf)` > 0 cuts that many bytes off the front
        as a line of their own (a prompt has no line end).
        """
        while True:
            line = self._cut(partial)
            if line is not None:
                return line
            if time.monotonic() >= deadline or self.interrupted.is_set():
                return None
            self._fill()

    def pending(self, partial: Callable[[bytes], int] | None = None) -> list[bytes]:
        """Complete lines already received, without waiting (unprompted alarms, say)."""
        try:
            waiting = self.port.in_waiting
        except (serial.SerialException, OSError, TypeError) as e:
            raise Disconnected(f"read failed: {e}") from None
        if waiting:
            self._fill()
        out = []
        while (line := self._cut(partial)) is not None:
            out.append(line)
        return out

    def drain(self, seconds: float = 0.0) -> bytes:
        """Read and discard what arrives for a while (stale replies before a fresh start)."""
        end = time.monotonic() + seconds
        while True:
            self._fill()
            if time.monotonic() >= end:
                out, self.buf = self.buf, b""
                return out

    def interrupt(self) -> None:
        """End the wait for a reply now (from another thread): the runner, finding no reply,
        stops with the fault already latched, never retrying the command."""
        self.interrupted.set()

    def close(self) -> None:
        try:
            self.port.close()
        except Exception:  # closing a dead port must not mask the fault being reported
            pass
        with self.lock:
            if self.log:
                self.log.close()
                self.log = None
