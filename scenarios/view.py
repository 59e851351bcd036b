"""Open a run's rerun recording: ``masmpc view OUT_DIR [--web]``.

:func:`find_recording` finds the run's ``.rrd`` (the one its manifest ``run.json`` lists, else the only
``.rrd`` in the folder); :func:`viewer_command` gives the command line that opens it; :func:`view` runs it.

- Native (``masmpc view OUT_DIR``): ``rerun FILE`` (the viewer of the rerun-sdk installed with the package;
  it needs a display, so without ``DISPLAY`` / ``WAYLAND_DISPLAY`` on Linux the command says to use ``--web``).
- Web (``masmpc view OUT_DIR --web``): ``rerun FILE --serve-web --web-viewer-port PORT --port GRPC_PORT
  --bind ADDRESS`` (rerun-sdk 0.41: ``--serve-web`` hosts the web viewer over HTTP on ``--web-viewer-port``
  and a gRPC server on ``--port`` that holds the loaded recording; the page at
  ``http://HOST:PORT/?url=rerun%2Bhttp%3A%2F%2FHOST%3AGRPC_PORT%2Fproxy`` connects to it). Both ports must be
  reachable from the browser: on a remote machine keep the default ``--bind 127.0.0.1`` and tunnel both
  (``ssh -L PORT:localhost:PORT -L GRPC_PORT:localhost:GRPC_PORT host``), or bind ``0.0.0.0`` and pass
  ``host=`` (``--host``) as the machine's name the browser uses. The browser needs WebGL or WebGPU.

Every refusal is a :class:`scenarios.ScenarioError` naming the folder or the option (the command line maps
it to exit 2).
"""

from __future__ import annotations

import contextlib
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.parse
import urllib.request
from dataclasses import dataclass
from pathlib import Path

from .errors import ScenarioError

__all__ = ["ViewCommand", "WebViewer", "find_recording", "find_rerun", "serve_web", "view", "viewer_command"]

_NO_PROXY = urllib.request.build_opener(urllib.request.ProxyHandler({}))  # the probe is local: no http_proxy
_ANSI = re.compile(r"\x1b\[[0-9;]*m")  # rerun colours its log lines
DEFAULT_WEB_PORT = 9090  #: rerun's default web viewer port
DEFAULT_GRPC_PORT = 9876  #: rerun's default gRPC port


@dataclass(frozen=True)
class ViewCommand:
    """The viewer command for a recording.

    Attributes
    ----------
    argv : tuple of str
        The command line (``argv[0]`` the rerun executable).
    recording : Path
        The ``.rrd`` it opens.
    url : str or None
        The address to open in a browser (web viewer only).
    """

    argv: tuple[str, ...]
    recording: Path
    url: str | None = None


def find_recording(out_dir) -> Path:
    """The rerun recording of the run in ``out_dir``.

    The ``.rrd`` the manifest ``run.json`` lists (scenarios.outputs), else the only ``*.rrd`` in the folder.

    Raises
    ------
    ScenarioError
        ``out_dir`` is not a folder, holds no recording (e.g. a run with ``--no-rrd``), or several without a
        manifest naming one.
    """
    from .outputs import listed_file, read_manifest

    folder = Path(out_dir)
    if not folder.is_dir():
        raise ScenarioError(f"OUT_DIR: expected the output folder of a run (masmpc run ... --out OUT_DIR), got "
                            f"{str(folder)!r}, which is {'a file' if folder.exists() else 'not there'}")
    manifest = read_manifest(folder)
    # a name the manifest lists is read inside the folder or refused (no '..', no link out of it), and so is
    # a recording found without one
    where = f"{folder / 'run.json'}: files"
    listed = [] if manifest is None else [listed_file(folder, name, what=where) for name, _size in manifest.files
                                          if str(name).endswith(".rrd")]
    found = [p for p in listed if p.is_file()] or [listed_file(folder, p.name, what=f"OUT_DIR {str(folder)!r}")
                                                   for p in sorted(folder.glob("*.rrd")) if not p.name.startswith(".")]
    if not found:
        raise ScenarioError(f"OUT_DIR {str(folder)!r}: no rerun recording (*.rrd) in the folder: the run was made "
                            "with --no-rrd, did not finish, or the folder is not a run's output")
    if len(found) > 1:
        raise ScenarioError(f"OUT_DIR {str(folder)!r}: several recordings ({', '.join(p.name for p in found)}) "
                            "and no manifest naming one: open one with 'rerun FILE'")
    return found[0]


def find_rerun(rerun: str | os.PathLike | None = None) -> Path:
    """The rerun viewer executable: ``rerun`` given, else the one beside this Python (the venv's, from
    rerun-sdk), else ``rerun`` on ``PATH``.

    Raises
    ------
    ScenarioError
        No viewer found (install rerun-sdk, the package's dependency).
    """
    if rerun is not None:
        p = Path(rerun)
        if not (p.is_file() and os.access(p, os.X_OK)):
            raise ScenarioError(f"rerun: expected the rerun viewer executable, got {str(p)!r} (not an executable "
                                "file)")
        return p
    beside = Path(sys.executable).parent / "rerun"
    if beside.is_file() and os.access(beside, os.X_OK):
        return beside
    found = shutil.which("rerun")
    if found is None:
        raise ScenarioError("no rerun viewer: neither beside this Python "
                            f"({beside}) nor on PATH; install rerun-sdk (pip install rerun-sdk==0.41.*)")
    return Path(found)


def _port(value, what: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not 1 <= value <= 65535:
        raise ScenarioError(f"{what}: expected a TCP port 1..65535, got {value!r}")
    return value


def viewer_command(recording, *, web: bool = False, port: int = DEFAULT_WEB_PORT,
                   grpc_port: int = DEFAULT_GRPC_PORT, bind: str = "127.0.0.1", host: str | None = None,
                   rerun: str | os.PathLike | None = None) -> ViewCommand:
    """The command line that opens ``recording`` (native viewer, or the web viewer with ``web``).

    Parameters
    ----------
    recording : path-like
        The ``.rrd`` file.
    web : bool
        Serve rerun's web viewer instead of opening the native one.
    port : int
        Web only: HTTP port of the web viewer (rerun's ``--web-viewer-port``).
    grpc_port : int
        Web only: port of rerun's gRPC server holding the recording (rerun's ``--port``).
    bind : str
        Web only: address both servers listen on (rerun's ``--bind``; its own default is ``0.0.0.0``, ours
        the loopback: tunnel the two ports to reach it from another machine).
    host : str, optional
        Web only: the host name the browser uses, in the printed address (default ``localhost`` for a
        loopback or wildcard bind, else ``bind``).
    rerun : path-like, optional
        The rerun executable (default :func:`find_rerun`).

    Raises
    ------
    ScenarioError
        No such recording, a port outside 1..65535, equal ports, no viewer.
    """
    rec = Path(recording)
    if not rec.is_file():
        raise ScenarioError(f"recording: expected a rerun .rrd file, got {str(rec)!r} (no such file)")
    exe = str(find_rerun(rerun))
    if not web:
        return ViewCommand(argv=(exe, str(rec)), recording=rec)
    port, grpc_port = _port(port, "port"), _port(grpc_port, "grpc_port")
    if port == grpc_port:
        raise ScenarioError(f"port, grpc_port: the web viewer and the gRPC server need two ports, got {port} for "
                            "both")
    if not isinstance(bind, str) or not bind or any(c.isspace() for c in bind):
        raise ScenarioError(f"bind: expected an IP address to listen on (e.g. 127.0.0.1 or 0.0.0.0), got {bind!r}")
    if host is None:
        host = "localhost" if bind in ("127.0.0.1", "::1", "0.0.0.0", "::", "localhost") else bind
    grpc = urllib.parse.quote(f"rerun+http://{host}:{grpc_port}/proxy", safe="")
    url = f"http://{host}:{port}/?url={grpc}"
    argv = (exe, str(rec), "--serve-web", "--web-viewer-port", str(port), "--port", str(grpc_port),
            "--bind", bind)
    return ViewCommand(argv=argv, recording=rec, url=url)


def _signal_group(proc: subprocess.Popen, sig: int) -> None:
    with contextlib.suppress(ProcessLookupError, PermissionError):
        os.killpg(proc.pid, sig)  # the group created for this server only (start_new_session=True)


def _group_alive(proc: subprocess.Popen) -> bool:
    try:
        os.killpg(proc.pid, 0)
    except (ProcessLookupError, PermissionError):
        return False
    return True


def _has_display() -> bool:
    return sys.platform != "linux" or bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


@dataclass(eq=False)
class WebViewer:
    """A running ``rerun --serve-web`` process (from :func:`serve_web`); a context manager that stops it."""

    command: ViewCommand
    process: subprocess.Popen

    @property
    def url(self) -> str:
        """The address to open in a browser."""
        return self.command.url

    def stop(self, timeout: float = 10.0) -> int:
        """Stop the server (SIGTERM, then SIGKILL after ``timeout`` s); returns its exit code.

        The signal goes to the server's own process group (it was started in a new session): the venv's
        ``rerun`` is a Python wrapper that runs the viewer binary as a child, which must stop too.
        """
        for sig in (signal.SIGTERM, signal.SIGKILL):
            _signal_group(self.process, sig)
            deadline = time.monotonic() + timeout
            while time.monotonic() < deadline:  # until the wrapper and the viewer binary are both gone
                if self.process.poll() is not None and not _group_alive(self.process):
                    return self.process.returncode
                time.sleep(0.05)
        return self.process.wait(timeout)

    def __enter__(self) -> WebViewer:
        return self

    def __exit__(self, *exc) -> None:
        self.stop()


def serve_web(recording, *, port: int = DEFAULT_WEB_PORT, grpc_port: int = DEFAULT_GRPC_PORT,
              bind: str = "127.0.0.1", host: str | None = None, rerun=None, timeout: float = 30.0,
              quiet: bool = True) -> WebViewer:
    """Start rerun's web viewer serving ``recording`` and wait until its page answers over HTTP.

    Parameters
    ----------
    recording, port, grpc_port, bind, host, rerun
        As :func:`viewer_command`.
    timeout : float
        Seconds to wait for the page.
    quiet : bool
        Discard rerun's own log lines (else they go to this process's stderr).

    Returns
    -------
    WebViewer
        The running server; stop it with :meth:`WebViewer.stop` or a ``with`` block.

    Raises
    ------
    ScenarioError
        As :func:`viewer_command`; a port something already listens on (checked before rerun starts);
        rerun exited before serving (its last output is in the message) or did not answer within
        ``timeout``.
    """
    cmd = viewer_command(recording, web=True, port=port, grpc_port=grpc_port, bind=bind, host=host, rerun=rerun)
    for what, p in (("port", port), ("grpc_port", grpc_port)):
        _check_free(bind, p, what)
    env = {**os.environ, "RERUN_ANALYTICS": "0"}  # rerun's first run otherwise prints an analytics notice
    out = subprocess.PIPE if quiet else None
    proc = subprocess.Popen(cmd.argv, stdout=subprocess.DEVNULL, stderr=out, env=env, start_new_session=True)
    server = WebViewer(cmd, proc)
    probe = f"http://{'127.0.0.1' if bind in ('0.0.0.0', 'localhost') else bind}:{port}/"
    if ":" in bind and bind != "localhost":
        probe = f"http://[{'::1' if bind == '::' else bind}]:{port}/"
    deadline = time.monotonic() + timeout
    while True:
        if proc.poll() is not None:
            raise ScenarioError(f"rerun --serve-web exited with code {proc.returncode} before serving "
                                f"(port {port}, grpc_port {grpc_port}): {_tail(proc) or 'no output'}")
        try:
            with _NO_PROXY.open(probe, timeout=2.0) as resp:
                if resp.status == 200:
                    break
        except (urllib.error.URLError, OSError):
            pass
        if time.monotonic() > deadline:
            server.stop()
            raise ScenarioError(f"rerun --serve-web did not answer on {probe} within {timeout:g} s: "
                                f"{_tail(proc) or 'no output'}")
        time.sleep(0.2)
    if proc.stderr is not None:  # keep the pipe from filling: rerun logs little, but never block on it
        _drain(proc.stderr)
    return server


def _check_free(bind: str, port: int, what: str) -> None:
    """Refuse a port something already listens on (rerun 0.41 usually exits with "Address already in use"
    then, but not always: it can also hang without serving)."""
    family = socket.AF_INET6 if ":" in bind else socket.AF_INET
    with socket.socket(family, socket.SOCK_STREAM) as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # as rerun's own listeners: TIME_WAIT is free
        try:
            s.bind(("127.0.0.1" if bind == "localhost" else bind, port))
        except OSError as exc:
            raise ScenarioError(f"{what}: {bind}:{port} is not free ({exc.strerror or exc}): pick another with "
                                f"--{what.replace('_', '-')}") from None


def _tail(proc: subprocess.Popen) -> str:
    """The last lines rerun wrote to stderr (it has exited), without colour codes."""
    err = _ANSI.sub("", proc.stderr.read().decode(errors="replace")) if proc.stderr else ""
    return " ".join(err.strip().splitlines()[-2:])[-400:]


def _drain(stream) -> None:
    import threading

    threading.Thread(target=lambda: [None for _ in iter(lambda: stream.read(4096), b"")], daemon=True).start()


def view(out_dir, *, web: bool = False, port: int = DEFAULT_WEB_PORT, grpc_port: int = DEFAULT_GRPC_PORT,
         bind: str = "127.0.0.1", host: str | None = None, rerun=None, log=print,
         argv_only: bool = False) -> ViewCommand:
    """Open the recording of the run in ``out_dir``: spawn the native viewer, or serve the web viewer and
    print its address (then wait until Ctrl-C, which stops the server).

    Parameters
    ----------
    out_dir : path-like
        A run's output folder.
    web, port, grpc_port, bind, host, rerun
        As :func:`viewer_command`.
    log : callable
        Receives the lines to show (the address).
    argv_only : bool
        Only return the command, spawn nothing.

    Returns
    -------
    ViewCommand

    Raises
    ------
    ScenarioError
        No recording, no viewer, bad ports, no display for the native viewer, the web server not starting.
    """
    rec = find_recording(out_dir)
    cmd = viewer_command(rec, web=web, port=port, grpc_port=grpc_port, bind=bind, host=host, rerun=rerun)
    if argv_only:
        return cmd
    if not web:
        if not _has_display():
            raise ScenarioError("no display (neither DISPLAY nor WAYLAND_DISPLAY is set) for the native viewer: "
                                "use 'masmpc view OUT_DIR --web' and open the printed address in a browser")
        log(f"opening {rec} in the rerun viewer: {' '.join(cmd.argv)}")
        proc = subprocess.Popen(cmd.argv)
        try:
            proc.wait()
        except KeyboardInterrupt:
            proc.terminate()
            proc.wait(10)
            raise
        if proc.returncode != 0:
            raise ScenarioError(f"the rerun viewer exited with code {proc.returncode} ({' '.join(cmd.argv)})")
        return cmd
    server = serve_web(rec, port=port, grpc_port=grpc_port, bind=bind, host=host, rerun=rerun)
    log(f"serving {rec} with rerun's web viewer; open this address in a browser (WebGL or WebGPU needed):")
    log(f"  {server.url}")
    if bind in ("127.0.0.1", "::1", "localhost"):
        log(f"  from another machine: ssh -L {port}:localhost:{port} -L {grpc_port}:localhost:{grpc_port} "
            "<this host>, then open the address there")
    log("Ctrl-C stops the server")
    try:
        while server.process.poll() is None:
            time.sleep(0.5)
    except KeyboardInterrupt:
        server.stop()
        raise
    return cmd

