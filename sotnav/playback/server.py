"""A meshcat server subprocess on the loopback interface, owned and stopped by its creator."""

from __future__ import annotations

import contextlib
import io
import subprocess
from collections.abc import Iterable
from types import TracebackType

import meshcat
import zmq
from meshcat.servers.zmqserver import start_zmq_server_as_subprocess

from sotnav.playback.errors import ViewerError
from sotnav.playback.scene import Command

#: How long to wait for the server to answer one request [ms].
REPLY_TIMEOUT_MS: int = 60_000


class MeshcatServer:
    """Starts meshcat's zmq + web server (bound to 127.0.0.1) and sends it commands.

    Use as a context manager, or call :meth:`close`; the server process is stopped either way.

    Attributes:
        web_url: URL of the viewer page served by the process, e.g. ``http://127.0.0.1:7000/static/``.
        zmq_url: Address of its command socket.
    """

    def __init__(self) -> None:
        try:
            process, zmq_url, web_url = start_zmq_server_as_subprocess()
        except (RuntimeError, OSError) as error:
            raise ViewerError(f"could not start the meshcat server: {error}") from error
        self._process: subprocess.Popen[bytes] | None = process
        self.zmq_url: str = zmq_url
        self.web_url: str = web_url
        try:
            # ViewerWindow prints the URL when it connects; the caller decides what to print.
            with contextlib.redirect_stdout(io.StringIO()):
                window = meshcat.visualizer.ViewerWindow(
                    zmq_url=zmq_url, start_server=False, server_args=[]
                )
        except zmq.ZMQError as error:
            self._stop_process()
            raise ViewerError(
                f"could not connect to the meshcat server at {zmq_url}: {error}"
            ) from error
        window.server_proc = process
        self._socket = window.zmq_socket
        self._socket.setsockopt(zmq.RCVTIMEO, REPLY_TIMEOUT_MS)
        self._socket.setsockopt(zmq.SNDTIMEO, REPLY_TIMEOUT_MS)
        self._socket.setsockopt(zmq.LINGER, 0)
        self._visualizer = meshcat.Visualizer(window=window)

    @property
    def visualizer(self) -> meshcat.Visualizer:
        """The meshcat visualizer connected to this server."""
        self._check_open()
        return self._visualizer

    @property
    def is_running(self) -> bool:
        """Whether the server process is alive."""
        return self._process is not None and self._process.poll() is None

    def _check_open(self) -> None:
        if not self.is_running:
            raise ViewerError(
                f"the meshcat server at {self.web_url} is not running (closed or crashed); "
                "start a new one"
            )

    def send(self, commands: Iterable[Command]) -> None:
        """Send meshcat commands, in order.

        Raises:
            ViewerError: If the server is stopped or does not answer within the timeout.
        """
        self._check_open()
        window = self._visualizer.window
        try:
            for command in commands:
                window.send(command)
        except zmq.ZMQError as error:
            raise ViewerError(
                f"the meshcat server at {self.zmq_url} did not answer within "
                f"{REPLY_TIMEOUT_MS / 1000:g} s: {error}"
            ) from error

    def static_html(self) -> str:
        """The current scene as one self-contained HTML page (meshcat's ``static_html``)."""
        self._check_open()
        try:
            return self._visualizer.static_html()
        except zmq.ZMQError as error:
            raise ViewerError(
                f"the meshcat server at {self.zmq_url} did not return its scene: {error}"
            ) from error

    def _stop_process(self) -> None:
        if self._process is None:
            return
        self._process.terminate()
        try:
            self._process.wait(timeout=5)
        except subprocess.TimeoutExpired:
            self._process.kill()
            self._process.wait()
        for stream in (self._process.stdout, self._process.stderr):
            if stream is not None:
                stream.close()
        self._process = None

    def close(self) -> None:
        """Stop the server process and close the command socket; safe to call twice."""
        self._stop_process()
        if not self._socket.closed:
            self._socket.close(linger=0)

    def __enter__(self) -> MeshcatServer:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        self.close()
