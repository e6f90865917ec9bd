"""Test doubles for the board's transport: an in-memory port, an interrupting port."""

from ihmkit.hw.board import protocol as bp


class ScriptedPort:
    """An in-memory port: each request line written is answered by ``respond(frame)``."""

    def __init__(self, respond, write_error=None):
        self.respond = respond
        self.write_error = write_error
        self.timeout = None
        self.rx = bytearray()
        self.written = []

    @property
    def in_waiting(self):
        return len(self.rx)

    def read(self, size):
        out = bytes(self.rx[:size])
        del self.rx[:size]
        return out

    def write(self, data):
        self.written.append(data)
        if self.write_error is not None:
            raise self.write_error
        self.rx += self.respond(bp.decode_frame(data))
        return len(data)

    def close(self):
        pass


class InterruptOnce:
    """Wraps a port: the first write goes out, then a KeyboardInterrupt hits."""

    def __init__(self, port):
        self._port = port
        self.armed = True

    def write(self, data):
        n = self._port.write(data)
        if self.armed:
            self.armed = False
            raise KeyboardInterrupt
        return n

    def __getattr__(self, name):
        return getattr(self._port, name)

    def __setattr__(self, name, value):
        if name in ("_port", "armed"):
            object.__setattr__(self, name, value)
        else:
            setattr(self._port, name, value)
