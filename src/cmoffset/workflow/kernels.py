"""Warm kernels: one server per workflow run forks each event's Jupyter kernel with its imports done.

A kernel started afresh for every event pays about 1 CPU s for its own start-up and 2.5 CPU s
for the imports of numpy, scipy, pandas, xarray, matplotlib and the library: a third of what the
event costs (``benchmarks/step_timing.py``). The kernel server imports them once (:data:`PRELOAD`).
For each request it forks a process, which becomes an ordinary IPython kernel (ipykernel's
``IPKernelApp``, started as ``ipykernel_launcher`` starts it) in the requester's working folder,
environment and standard output and error. The chain (:mod:`cmoffset.workflow.chain`) then talks
to it as to any kernel. The server also runs the workflow's commands (:data:`RUNNABLE`: the
chain itself, the fetch step) in forks, for :mod:`cmoffset.workflow.warm`: their imports done,
the job's own process only waits for the exit status.

What the fork must not change:

* **The code.** The server records the content of every module of the package it imported. A
  request after one of them changed is refused, and so is one from another interpreter
  (``sys.prefix``), kernel spec, copy of the package or start-up environment
  (:func:`startup_environment`); the chain then starts a kernel afresh, the command runs in the
  job's own process.
* **What the notebooks see.** Nothing is preloaded that acts on import on the kernel it finds:
  :mod:`cmoffset.workflow.plots` picks the matplotlib backend and the inline figure format, so it
  and the modules that import it (:data:`KERNEL_BOUND`) are left to the kernel. In the forked
  process the root logger has no handlers, the signal handlers are Python's, matplotlib's backend
  is the one a fresh kernel gets (``MPLBACKEND``, or the inline backend), and ``sys.path`` and
  ``sys.argv`` are as ``ipykernel_launcher`` leaves them. ``tests/workflow/test_kernels.py``
  compares a forked kernel with a fresh one.
* **Lifetimes.** A kernel ends with the chain that asked for it: the chain shuts it down, and the
  kernel itself checks twice a second that its chain still runs. The server ends with the
  Snakemake run that started it (``onsuccess``/``onerror``), or when that process is gone.

None of this is needed for a correct result. Without a server (cluster jobs, ``--sdm conda``,
``snakemake --no-hooks``, ``CMOFFSET_KERNEL_SERVER=off``), or when the server refuses, the chain
starts a kernel afresh, as papermill does.

::

    PYTHON [OPTIONS] -m cmoffset.workflow.kernels serve --dir DIR --owner PID   # what start_server runs
"""

from __future__ import annotations

import argparse
import hashlib
import json
import logging
import os
import select
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

from cmoffset.errors import CmoffsetError

log = logging.getLogger(__name__)

#: the environment variable that names the server's socket for the chains (``off``: no server)
SERVER_ENV = "CMOFFSET_KERNEL_SERVER"
#: what the server imports before it forks: the notebooks', the kernel's, the chain's and the fetch's
PRELOAD = (
    "numpy", "scipy.signal", "scipy.stats", "scipy.interpolate", "scipy.linalg", "scipy.optimize",
    "pandas", "xarray", "matplotlib.pyplot", "IPython", "ipykernel.kernelapp", "ipykernel.ipkernel",
    "cmoffset.atomic", "cmoffset.frames", "cmoffset.io", "cmoffset.event",
    "cmoffset.attitude.rates", "cmoffset.estimator.filters", "cmoffset.estimator.kinematics",
    "cmoffset.estimator.lsq", "cmoffset.estimator.prepare", "cmoffset.mission.aggregate",
    "cmoffset.mission.calibration", "cmoffset.workflow.cli", "cmoffset.workflow.provenance",
    "cmoffset.workflow.report", "cmoffset.workflow.chain", "cmoffset.sources",
    "papermill", "nbclient", "nbformat", "jupyter_client.manager",
)
#: the commands the server runs in a fork (``op: run``; ``python -m cmoffset.workflow.warm``)
RUNNABLE = ("cmoffset.workflow.chain", "cmoffset.workflow.cli")
#: modules that act on the kernel they are imported into (never preloaded)
KERNEL_BOUND = ("cmoffset.workflow.plots", "cmoffset.workflow.pipeline", "cmoffset.workflow.mission_results",
                "matplotlib_inline.backend_inline")
#: environment variables read when the interpreter or a preloaded library starts (flags, locale,
#: thread pools, caches): a request whose values differ from the server's is refused
STARTUP_ENV_PREFIXES = ("PYTHON", "LC_", "OMP_", "OPENBLAS_", "GOTO_", "MKL_", "VECLIB_", "NUMEXPR_", "JUPYTER",
                        "IPYTHON", "MPLCONFIGDIR", "XDG_", "HDF5_")
#: the thread-count variables Snakemake sets for a job to its ``threads``
THREAD_ENV = ("OMP_NUM_THREADS", "GOTO_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS",
              "VECLIB_MAXIMUM_THREADS", "NUMEXPR_NUM_THREADS")
STARTUP_ENV = ("LANG", "LANGUAGE", "HOME", "TZ")
#: the backend a kernel gives matplotlib when MPLBACKEND is not set (ipykernel's kernelapp)
INLINE_BACKEND = "module://matplotlib_inline.backend_inline"
#: how long a chain waits for its kernel (the server may still be importing)
REQUEST_TIMEOUT_S = 120.0
#: how often a forked kernel checks that its chain runs, and the server its owner
POLL_S = 0.5
_MAX_MESSAGE = 1 << 22


class KernelServerError(CmoffsetError):
    """The kernel server cannot serve this request (the chain then starts a kernel afresh)."""


# ---------------------------------------------------------------------------------------------
# what the server checks before it forks


def package_sources(modules=None) -> dict[str, str]:
    """The SHA-256 of the source file of every imported module of this package.

    Parameters
    ----------
    modules : mapping, optional
        Module name to module (default ``sys.modules``).

    Returns
    -------
    dict
        File path to the hex digest of its content.
    """
    modules = sys.modules if modules is None else modules
    out = {}
    for name, module in list(modules.items()):
        path = getattr(module, "__file__", None)
        if (name == "cmoffset" or name.startswith("cmoffset.")) and path and path.endswith(".py"):
            out[path] = _sha256(path)
    return out


def _sha256(path: str) -> str:
    try:
        return hashlib.sha256(Path(path).read_bytes()).hexdigest()
    except OSError:
        return "missing"


def changed_sources(recorded: dict[str, str]) -> list[str]:
    """The files of ``recorded`` whose content is no longer what was recorded (or that are gone).

    Parameters
    ----------
    recorded : dict
        From :func:`package_sources`.

    Returns
    -------
    list of str
        Their paths, sorted.
    """
    return sorted(path for path, digest in recorded.items() if _sha256(path) != digest)


def startup_environment(environ) -> dict:
    """The variables of ``environ`` an interpreter and its preloaded libraries read at start.

    Parameters
    ----------
    environ : mapping

    Returns
    -------
    dict
        Those of :data:`STARTUP_ENV` and :data:`STARTUP_ENV_PREFIXES` (not :data:`SERVER_ENV`).
    """
    return {k: v for k, v in environ.items()
            if k != SERVER_ENV and (k in STARTUP_ENV or k.startswith(STARTUP_ENV_PREFIXES))}


def refusal(server: dict, request: dict, changed: list[str]) -> str | None:
    """Why the server must not fork a kernel for ``request``, or None.

    Parameters
    ----------
    server : dict
        The server's ``prefix`` (``sys.prefix``), ``kernel`` (its kernel's name and
        :func:`kernel_command`), ``package`` (the package's folder) and, optionally, ``env``
        (its :func:`startup_environment`).
    request : dict
        The chain's ``prefix``, ``kernel``, ``package`` and ``env`` (all of its environment).
    changed : list of str
        The package's sources changed since the server imported them (:func:`changed_sources`).

    Returns
    -------
    str or None
        The reason, for the chain's log.
    """
    if request.get("prefix") != server["prefix"] or ("kernel" in request and request["kernel"] != server["kernel"]):
        return (f"another interpreter or kernel ({request.get('prefix')}, {request.get('kernel')}; "
                f"the server runs {server['prefix']}, {server['kernel']})")
    if "env" in server:
        ours, theirs = server["env"], startup_environment(request.get("env", {}))
        differ = sorted(k for k in set(ours) | set(theirs) if ours.get(k) != theirs.get(k))
        if differ:
            return f"another start-up environment ({', '.join(differ)} differ from the server's)"
    if request.get("package") != server["package"]:
        return f"another copy of the package ({request.get('package')}; the server imported {server['package']})"
    if changed:
        shown = ", ".join(Path(p).name for p in changed[:5]) + (" ..." if len(changed) > 5 else "")
        return f"the package changed since the server imported it ({shown})"
    return None


def kernel_command(kernel_name: str = "python3") -> list[str]:
    """The interpreter and its options with which the Jupyter kernel ``kernel_name`` starts.

    The server runs with them, so that a forked kernel has the interpreter flags of a fresh one
    (the project's kernel spec starts Python with ``-Xfrozen_modules=off``).

    Parameters
    ----------
    kernel_name : str
        A kernel spec whose command is ``PYTHON [OPTIONS] -m ipykernel_launcher -f {connection_file}``.

    Returns
    -------
    list of str
        ``[PYTHON, *OPTIONS]``; ``python``, ``python3`` and ``python3.X`` are this interpreter, as
        jupyter_client reads them.

    Raises
    ------
    KernelServerError
        No such kernel spec, or one that is not an IPython kernel of a Python interpreter.
    """
    from jupyter_client.kernelspec import NoSuchKernel, get_kernel_spec

    try:
        argv = list(get_kernel_spec(kernel_name).argv)
    except NoSuchKernel as exc:
        raise KernelServerError(f"no Jupyter kernel {kernel_name!r}") from exc
    if "-m" not in argv or argv[argv.index("-m") + 1:argv.index("-m") + 2] != ["ipykernel_launcher"]:
        raise KernelServerError(f"the kernel {kernel_name!r} is not started as '-m ipykernel_launcher': {argv}")
    head = argv[:argv.index("-m")]
    if head and head[0] in ("python", f"python{sys.version_info[0]}", "python%d.%d" % sys.version_info[:2]):
        head[0] = sys.executable
    return head


# ---------------------------------------------------------------------------------------------
# the server


def _package_dir() -> str:
    """The folder of the package this module belongs to."""
    return str(Path(__file__).resolve().parents[1])


def preload() -> None:
    """Import :data:`PRELOAD`, and warm what the first figure and the first netCDF file would pay.

    Raises
    ------
    KernelServerError
        A preloaded module imported one of :data:`KERNEL_BOUND`.
    """
    import importlib

    for name in PRELOAD:
        importlib.import_module(name)
    bound = [name for name in KERNEL_BOUND if name in sys.modules]
    if bound:
        raise KernelServerError(f"preloading imported {bound}, which act on the kernel they are imported into")
    import xarray

    xarray.backends.list_engines()      # the backends' entry points, read once


#: the signal handlers of a new interpreter (SIGPIPE and SIGXFSZ ignored, SIGINT raising
#: KeyboardInterrupt), taken at import, before the server sets its own
_INTERPRETER_SIGNALS = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGCHLD,
                                                               signal.SIGHUP, signal.SIGPIPE, signal.SIGXFSZ)}


class KernelServer:
    """Fork a kernel for each chain that asks, on a Unix socket in ``directory``.

    Parameters
    ----------
    directory : path
        A private folder (mode 0700): the socket ``kernels.sock`` and the kernels' connection files.
    owner : int
        The process whose end ends the server (the Snakemake run).
    kernel_name : str
        The kernel it forks (its spec's interpreter and options are the server's own).
    """

    def __init__(self, directory, owner: int, kernel_name: str = "python3"):
        self.directory = Path(directory)
        self.owner = int(owner)
        self.socket_path = str(self.directory / "kernels.sock")
        self.identity = {"prefix": sys.prefix, "package": _package_dir(),
                         "kernel": [kernel_name, kernel_command(kernel_name)],
                         "env": startup_environment(os.environ)}
        self.sources: dict[str, str] = {}
        self.children: dict[int, dict] = {}
        self.usage: dict[int, list[float]] = {}
        self._stop = False

    def serve(self) -> None:
        """Bind, preload, then serve until stopped (SIGTERM or a ``stop`` request) or the owner is gone."""
        listener = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        listener.bind(self.socket_path)
        listener.listen(64)             # chains that ask during the imports wait in the backlog
        signal.signal(signal.SIGTERM, lambda *_: setattr(self, "_stop", True))
        t0 = time.process_time()
        preload()
        self.sources = package_sources()
        log.info("ready: %d modules, %d of the package, in %.2f CPU s", len(sys.modules), len(self.sources),
                 time.process_time() - t0)
        try:
            while not self._stop and _alive(self.owner):
                self._reap()
                ready, _, _ = select.select([listener], [], [], POLL_S)
                if ready:
                    conn, _ = listener.accept()
                    try:
                        self._handle(conn, listener)
                    except Exception as exc:      # one bad request must not end the server
                        log.warning("request failed: %s: %s", type(exc).__name__, exc)
                    finally:
                        conn.close()
        finally:
            listener.close()
            self._reap()
            for pid in list(self.children):
                _signal(pid, signal.SIGTERM)
            log.info("stopped; %d processes forked (kernels and commands), %.1f CPU s in all", len(self.usage),
                     sum(u + s for u, s in self.usage.values()))
            self._clean_up()

    def _clean_up(self) -> None:
        """Remove the socket and the connection files; the folder too when nothing else is in it
        (a server whose owner died leaves no litter; its log, when kept there, stays)."""
        Path(self.socket_path).unlink(missing_ok=True)
        for f in self.directory.glob("kernel-*.json"):
            f.unlink(missing_ok=True)
        try:
            self.directory.rmdir()
        except OSError:
            pass

    def _reap(self) -> None:
        while self.children:
            try:
                pid, _status, rusage = os.wait4(-1, os.WNOHANG)
            except ChildProcessError:
                self.children.clear()
                return
            if pid == 0:
                return
            info = self.children.pop(pid, {})
            self.usage[pid] = [rusage.ru_utime, rusage.ru_stime]
            log.info("%s %d for %s ended: %.2f s user, %.2f s system", info.get("what", "process"), pid,
                     info.get("chain"), rusage.ru_utime, rusage.ru_stime)

    def _handle(self, conn: socket.socket, listener: socket.socket) -> None:
        conn.settimeout(10.0)
        request, fds = _receive(conn)
        op = request.get("op")
        if op == "stop":
            self._stop = True
            _send(conn, {"stopped": True})
            return
        if op == "usage":
            self._reap()
            _send(conn, {"usage": {str(k): v for k, v in self.usage.items()},
                         "running": sorted(self.children)})
            return
        if op not in ("kernel", "run") or len(fds) != 2:
            _send(conn, {"error": f"unknown request {op!r}, or not its two streams"})
            for fd in fds:
                os.close(fd)
            return
        reason = refusal(self.identity, request, changed_sources(self.sources))
        if op == "run" and request.get("module") not in RUNNABLE:
            reason = f"{request.get('module')!r} is not one of the commands it runs ({', '.join(RUNNABLE)})"
        if reason:
            _send(conn, {"error": reason})
            for fd in fds:
                os.close(fd)
            return
        sys.stdout.flush()
        sys.stderr.flush()
        for handler in logging.getLogger().handlers:
            handler.flush()
        pid = os.fork()
        if pid == 0:                      # the child never returns into the server
            code = 1
            try:
                listener.close()
                if op == "kernel":
                    code = _become_kernel(conn, request, fds, self.directory)
                else:
                    code = _become_command(conn, request, fds)
            finally:
                os._exit(code)
        for fd in fds:
            os.close(fd)
        what = "kernel" if op == "kernel" else request["module"]
        self.children[pid] = {"chain": request.get("pid"), "what": what}
        log.info("%s %d for %s (%s)", what, pid, request.get("pid"), request.get("cwd"))


def _take_over(request: dict, fds: list[int]) -> None:
    """In a forked process: the requester's standard output and error, folder and environment;
    the signal handlers of a new interpreter, a bare root logger; end with the requester."""
    for sig, handler in _INTERPRETER_SIGNALS.items():
        signal.signal(sig, handler)
    os.setpgid(0, 0)
    devnull = os.open(os.devnull, os.O_RDONLY)
    os.dup2(devnull, 0)
    os.dup2(fds[0], 1)
    os.dup2(fds[1], 2)
    for fd in (devnull, *fds):
        os.close(fd)
    root = logging.getLogger()
    for handler in list(root.handlers):
        root.removeHandler(handler)
    root.setLevel(logging.WARNING)
    os.chdir(request["cwd"])
    os.environ.clear()
    os.environ.update(request["env"])
    _watch(int(request["pid"]))


def _become_command(conn: socket.socket, request: dict, fds: list[int]) -> int:
    """In the forked process: run ``request["module"]``'s ``main(argv)`` as ``python -m`` would, in
    the requester's streams, folder and environment; answer with its exit status."""
    import importlib
    import traceback

    code = 1
    try:
        _take_over(request, fds)
        sys.path[0] = request.get("path0", sys.path[0])           # what -m puts first: the folder
        module = importlib.import_module(request["module"])
        sys.argv = [module.__file__, *request["argv"]]
        try:
            code = module.main(list(request["argv"]))
        except SystemExit as exc:
            code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
        except BaseException:
            traceback.print_exc()
            code = 1
        code = 0 if code is None else int(code)
    finally:
        import atexit

        atexit._run_exitfuncs()              # what the interpreter runs at exit (the fork ends with os._exit)
        sys.stdout.flush()
        sys.stderr.flush()
        try:
            _send(conn, {"exit": code})
        except OSError:
            pass
    return code


def _become_kernel(conn: socket.socket, request: dict, fds: list[int], directory: Path) -> int:
    """In the forked process: take the chain's streams, folder and environment, start the kernel,
    answer with its pid and connection file, and run it. Returns the exit status."""
    try:
        _take_over(request, fds)
        os.environ.pop(SERVER_ENV, None)
        os.environ["JPY_PARENT_PID"] = str(request["pid"])     # as jupyter_client's launcher sets it
        import matplotlib

        # what matplotlib's import makes of MPLBACKEND, which ipykernel sets before its first import
        matplotlib.rcParams["backend"] = os.environ.get("MPLBACKEND") or INLINE_BACKEND
        import ipykernel_launcher  # noqa: F401  (its path is the kernel's sys.argv[0])
        from ipykernel.kernelapp import IPKernelApp

        if sys.path and sys.path[0] in ("", str(directory)):   # the server's start folder, as -m put it
            del sys.path[0]                                    # (ipykernel puts '' there again)
        connection_file = str(directory / f"kernel-{os.getpid()}.json")
        sys.argv = [ipykernel_launcher.__file__, "-f", connection_file]
        app = IPKernelApp.instance()
        app.initialize(["-f", connection_file])
        _send(conn, {"pid": os.getpid(), "connection_file": connection_file})
        conn.close()
    except BaseException as exc:
        try:
            _send(conn, {"error": f"the forked kernel did not start: {type(exc).__name__}: {exc}"})
        except OSError:
            pass
        return 1
    app.start()
    return 0


def _watch(pid: int) -> None:
    """End this process when ``pid`` is gone (a daemon thread)."""
    def watch():
        while _alive(pid):
            time.sleep(POLL_S)
        os._exit(0)
    threading.Thread(target=watch, name="cmoffset-chain-watch", daemon=True).start()


# ---------------------------------------------------------------------------------------------
# messages: one JSON line each way; the request carries the chain's stdout and stderr


def _send(conn: socket.socket, message: dict, fds=()) -> None:
    data = json.dumps(message).encode() + b"\n"
    if fds:
        socket.send_fds(conn, [data], list(fds))
    else:
        conn.sendall(data)


def _receive(conn: socket.socket) -> tuple[dict, list[int]]:
    data, fds, _flags, _addr = socket.recv_fds(conn, _MAX_MESSAGE, 4)
    while data and not data.endswith(b"\n"):
        more = conn.recv(_MAX_MESSAGE)
        if not more:
            break
        data += more
    if not data:
        for fd in fds:
            os.close(fd)
        raise KernelServerError("the other end closed the connection without a message")
    return json.loads(data), list(fds)


def _alive(pid: int) -> bool:
    """Whether process ``pid`` runs (a zombie does not)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return True
    return stat.rsplit(")", 1)[-1].split()[0] != "Z"


def _signal(pid: int, sig) -> None:
    try:
        os.kill(pid, sig)
    except ProcessLookupError:
        pass


# ---------------------------------------------------------------------------------------------
# the chain's side


def server_socket(environ=None) -> str | None:
    """The socket of this run's kernel server, or None (none started, or ``off``).

    Parameters
    ----------
    environ : mapping, optional
        Default ``os.environ``.

    Returns
    -------
    str or None
    """
    value = (os.environ if environ is None else environ).get(SERVER_ENV, "")
    return None if value in ("", "off") else value


def request_kernel(socket_path: str, kernel_name: str = "python3", timeout: float = REQUEST_TIMEOUT_S) -> dict:
    """Ask the server for a kernel; it gets this process's stdout, stderr, folder and environment.

    Parameters
    ----------
    socket_path : str
        :func:`server_socket`.
    kernel_name : str
        The kernel the chain would start (the server forks only its own).
    timeout : float
        Seconds to wait for the kernel.

    Returns
    -------
    dict
        The kernel's ``pid`` and ``connection_file``.

    Raises
    ------
    KernelServerError
        No server answers there, it refused (the reason), or it gave no kernel in time.
    """
    try:
        kernel = [kernel_name, kernel_command(kernel_name)]
    except KernelServerError as exc:
        raise KernelServerError(f"not a kernel the server can fork: {exc}") from exc
    conn = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    conn.settimeout(timeout)
    try:
        conn.connect(socket_path)
        sys.stdout.flush()
        sys.stderr.flush()
        _send(conn, {"op": "kernel", "kernel": kernel, **_requester()}, fds=(1, 2))
        reply, fds = _receive(conn)
    except (OSError, ValueError) as exc:
        raise KernelServerError(f"no kernel from the server at {socket_path} ({type(exc).__name__}: {exc})") from exc
    finally:
        conn.close()
    return _granted(reply, fds)


def _requester() -> dict:
    """What the server needs of this process to fork in its place (its streams go with the message)."""
    return {"pid": os.getpid(), "cwd": os.getcwd(), "env": dict(os.environ), "prefix": sys.prefix,
            "package": _package_dir()}


def _granted(reply: dict, fds) -> dict:
    """The server's answer, or its refusal raised (:class:`KernelServerError`)."""
    for fd in fds:
        os.close(fd)
    if "error" in reply:
        raise KernelServerError(f"the kernel server refused: {reply['error']}")
    return reply


def run_in_server(socket_path: str, module: str, argv: list[str]) -> int:
    """Have the server run ``module``'s ``main(argv)`` in a fork (its imports done), in this
    process's standard output and error, folder and environment, and wait for it.

    Parameters
    ----------
    socket_path : str
        :func:`server_socket`.
    module : str
        One of :data:`RUNNABLE`.
    argv : list of str
        Its arguments.

    Returns
    -------
    int
        Its exit status (1, with a message, when the forked process ended without one).

    Raises
    ------
    KernelServerError
        No server answers, or it refused (the reason): nothing was run.
    """
    conn = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    conn.settimeout(REQUEST_TIMEOUT_S)
    try:
        conn.connect(socket_path)
        _send(conn, {"op": "run", "module": module, "argv": list(argv), "path0": sys.path[0] if sys.path else "",
                     **_requester()}, fds=(1, 2))
    except OSError as exc:
        conn.close()
        raise KernelServerError(f"no kernel server at {socket_path} ({type(exc).__name__}: {exc})") from exc
    try:
        conn.settimeout(None)                # as long as the command runs
        reply, fds = _receive(conn)
    except (OSError, ValueError, KernelServerError) as exc:
        print(f"cmoffset: the process the kernel server forked for {module} ended without an exit status "
              f"({exc})", file=sys.stderr)
        return 1
    finally:
        conn.close()
    return int(_granted(reply, fds)["exit"])


def ask(socket_path: str, op: str, timeout: float = 10.0) -> dict:
    """Send the server a request without a kernel: ``usage`` (CPU seconds of the kernels it
    forked and that ended, by pid) or ``stop``.

    Parameters
    ----------
    socket_path : str
    op : {"usage", "stop"}
    timeout : float

    Returns
    -------
    dict
        The server's answer.

    Raises
    ------
    KernelServerError
        No server answers.
    """
    conn = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    conn.settimeout(timeout)
    try:
        conn.connect(socket_path)
        _send(conn, {"op": op})
        reply, _ = _receive(conn)
    except (OSError, ValueError) as exc:
        raise KernelServerError(f"no answer from the kernel server at {socket_path} ({exc})") from exc
    finally:
        conn.close()
    return reply


def forked_kernel_manager(kernel: dict, kernel_name: str = "python3"):
    """A jupyter_client kernel manager for a kernel the server forked (not a child of this process).

    Parameters
    ----------
    kernel : dict
        From :func:`request_kernel`.
    kernel_name : str
        The kernel's name, as papermill records it in the notebook.

    Returns
    -------
    jupyter_client.AsyncKernelManager
        One whose liveness, interrupt and shutdown act on the kernel's pid.
    """
    from jupyter_client.manager import AsyncKernelManager

    class ForkedKernelManager(AsyncKernelManager):
        """The kernel is not this process's child: liveness, interrupt and shutdown by its pid."""

        pid = int(kernel["pid"])

        @property
        def has_kernel(self) -> bool:
            return _alive(self.pid)

        async def _async_is_alive(self) -> bool:
            return _alive(self.pid)

        is_alive = _async_is_alive

        async def _async_interrupt_kernel(self) -> None:
            _signal(self.pid, signal.SIGINT)

        interrupt_kernel = _async_interrupt_kernel

        async def _async_shutdown_kernel(self, now: bool = False, restart: bool = False) -> None:
            _end(self.pid)
            Path(kernel["connection_file"]).unlink(missing_ok=True)

        shutdown_kernel = _async_shutdown_kernel

    km = ForkedKernelManager(kernel_name=kernel_name)
    km.load_connection_file(kernel["connection_file"])
    return km


def _end(pid: int, grace_s: float = 5.0) -> None:
    """SIGTERM, then SIGKILL if ``pid`` still runs after ``grace_s``."""
    _signal(pid, signal.SIGTERM)
    deadline = time.monotonic() + grace_s
    while _alive(pid) and time.monotonic() < deadline:
        time.sleep(0.02)
    if _alive(pid):
        _signal(pid, signal.SIGKILL)


# ---------------------------------------------------------------------------------------------
# the Snakemake run's side


def start_server(owner: int | None = None, log_file=None, environ=None, kernel_name: str = "python3",
                 threads: int | None = None) -> dict | None:
    """Start a kernel server for this run and name its socket in the environment of its jobs.

    Parameters
    ----------
    owner : int, optional
        The process whose end ends the server (default: this one).
    log_file : path, optional
        The server's log (default: in its folder, removed with it).
    environ : mutable mapping, optional
        Where :data:`SERVER_ENV` is set; default ``os.environ`` (the jobs inherit it). The
        server runs in this environment.
    kernel_name : str
        The kernel it forks.
    threads : int, optional
        Serve jobs of this many threads: the server runs with :data:`THREAD_ENV` set to it, as
        Snakemake sets them for such a job (a request with other values is refused).

    Returns
    -------
    dict or None
        ``pid``, ``socket``, ``dir`` and ``process`` of the server; None when
        ``CMOFFSET_KERNEL_SERVER=off``, or when it cannot start (the reason logged).
    """
    environ = os.environ if environ is None else environ
    if environ.get(SERVER_ENV) == "off":
        return None
    try:
        command = kernel_command(kernel_name)
    except KernelServerError as exc:
        log.warning("no kernel server: %s", exc)
        return None
    directory = tempfile.mkdtemp(prefix="cmoffset-kernels-")
    os.chmod(directory, 0o700)
    log_path = Path(log_file) if log_file else Path(directory) / "server.log"
    log_path.parent.mkdir(parents=True, exist_ok=True)
    env = dict(environ)
    env.pop(SERVER_ENV, None)
    if threads is not None:
        env.update({name: str(int(threads)) for name in THREAD_ENV})
    with open(log_path, "a") as out:
        proc = subprocess.Popen([*command, "-m", "cmoffset.workflow.kernels", "serve", "--dir", directory,
                                 "--owner", str(owner or os.getpid()), "--kernel", kernel_name],
                                stdin=subprocess.DEVNULL, stdout=out, stderr=subprocess.STDOUT, env=env,
                                start_new_session=True, cwd=directory)
    sock = str(Path(directory) / "kernels.sock")
    deadline = time.monotonic() + 30.0       # it binds before it imports: chains can queue at once
    while not Path(sock).exists():
        if proc.poll() is not None or time.monotonic() > deadline:
            log.warning("no kernel server (see %s): the kernels start afresh", log_path)
            stop_server({"pid": proc.pid, "socket": sock, "dir": directory, "process": proc}, environ)
            return None
        time.sleep(0.01)
    environ[SERVER_ENV] = sock
    return {"pid": proc.pid, "socket": sock, "dir": directory, "process": proc}


def stop_server(server: dict | None, environ=None) -> None:
    """Stop a server from :func:`start_server` and remove its folder.

    Parameters
    ----------
    server : dict or None
    environ : mutable mapping, optional
        Where :data:`SERVER_ENV` is removed; default ``os.environ``.
    """
    if not server:
        return
    environ = os.environ if environ is None else environ
    if environ.get(SERVER_ENV) == server["socket"]:
        del environ[SERVER_ENV]
    proc = server.get("process")
    _signal(server["pid"], signal.SIGTERM)
    if proc is not None:
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
    import shutil

    shutil.rmtree(server["dir"], ignore_errors=True)


def main(argv=None) -> int:
    """``python -m cmoffset.workflow.kernels serve --dir DIR --owner PID [--kernel NAME]``.

    Parameters
    ----------
    argv : list of str, optional

    Returns
    -------
    int
        0 when it stopped as asked, 1 when it could not start.
    """
    p = argparse.ArgumentParser(prog="python -m cmoffset.workflow.kernels", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="cmd", required=True)
    s = sub.add_parser("serve", help="serve kernels on DIR/kernels.sock until PID ends")
    s.add_argument("--dir", required=True)
    s.add_argument("--owner", type=int, required=True)
    s.add_argument("--kernel", default="python3", help="the Jupyter kernel it forks")
    a = p.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(levelname)s kernel server: %(message)s")
    try:
        KernelServer(a.dir, a.owner, a.kernel).serve()
    except Exception as exc:
        log.error("%s: %s", type(exc).__name__, exc)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
