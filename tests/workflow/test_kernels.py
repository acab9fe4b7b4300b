"""The kernel server (`cmoffset.workflow.kernels`): a forked kernel is a fresh kernel with its imports done.

* what a notebook can see of its kernel (folder, sys.path, argv, environment, matplotlib's backend
  and rcParams, logging, signal handlers, IPython's state, the inline figures) is the same in a
  kernel forked by the server and in one started afresh;
* the chain runs its steps in the forked kernel, and the server counts its CPU seconds;
* the server refuses a request once the package it imported has changed, and the chain then
  starts a kernel afresh and still runs;
* a forked kernel ends with its chain, even one killed without a chance to shut it down; the
  server ends with the process that owns it.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import nbformat
import pytest

from cmoffset.workflow import kernels
from testpaths import REPO_ROOT

PROBE = r'''
import os, sys, json, signal, logging, matplotlib
from IPython import get_ipython
ip = get_ipython()
state = {
    "cwd": os.getcwd(), "sys.path": sys.path,
    "argv": [os.path.basename(sys.argv[0])] + ["CONNECTION" if a.endswith(".json") else a for a in sys.argv[1:]],
    "env": {k: v for k, v in os.environ.items() if k != "JPY_PARENT_PID"},
    "jpy_parent_pid": os.environ.get("JPY_PARENT_PID"),
    "backend": matplotlib.get_backend(), "interactive": matplotlib.is_interactive(),
    "rcParams": {k: repr(v) for k, v in matplotlib.rcParams.items()},
    "root logger": [len(logging.getLogger().handlers), logging.getLogger().level],
    "signals": {s: repr(signal.getsignal(getattr(signal, s)))
                for s in ("SIGINT", "SIGTERM", "SIGCHLD", "SIGHUP", "SIGPIPE", "SIGXFSZ", "SIGUSR1")},
    "plots imported": "cmoffset.workflow.plots" in sys.modules,
    "history": ip.history_manager.enabled, "user names": sorted(k for k in ip.user_ns if not k.startswith("_")),
    "stdin is a tty": os.isatty(0), "pid": os.getpid(), "ppid": os.getppid(),
    "xoptions": sys._xoptions, "flags": repr(sys.flags), "executable": sys.executable,
}
json.dump(state, open(out, "w"), indent=1, default=str)
print("to stdout"); print("to stderr", file=sys.stderr)
import matplotlib.pyplot as plt
plt.plot([1, 2])
'''


def notebook(path, code, parameters="out = 'probe.json'"):
    nb = nbformat.v4.new_notebook()
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    param = nbformat.v4.new_code_cell(parameters)
    param.metadata["tags"] = ["parameters"]
    nb.cells = [param, nbformat.v4.new_code_cell(code)]
    nbformat.write(nb, path)
    return str(path)


def base_env(**extra) -> dict:
    env = {k: v for k, v in os.environ.items() if k != kernels.SERVER_ENV}
    env.update(extra)
    return env


def run_chain(tmp_path, nb, name, env, *params, check=True):
    proc = subprocess.run([sys.executable, "-m", "cmoffset.workflow.chain", "notebook", nb,
                           str(tmp_path / f"{name}.ipynb"), str(tmp_path / f"{name}.log"), *params],
                          env=env, cwd=tmp_path, capture_output=True, text=True, timeout=300)
    if check:
        assert proc.returncode == 0, proc.stderr[-3000:]
    return proc


@pytest.fixture(scope="module")
def server():
    env = base_env()                 # the server's environment (it is set there for the chains)
    handle = kernels.start_server(owner=os.getpid(), environ=env)
    yield handle
    kernels.stop_server(handle, environ=env)


@pytest.mark.parametrize("mplbackend", [None, "Agg"], ids=["inline", "MPLBACKEND=Agg"])
def test_a_forked_kernel_is_a_fresh_kernel(tmp_path, server, mplbackend):
    nb = notebook(tmp_path / "probe.ipynb", PROBE)
    env = base_env(PROBE_VAR="x")
    env.pop("MPLBACKEND", None)
    if mplbackend:
        env["MPLBACKEND"] = mplbackend
    fresh = run_chain(tmp_path, nb, "fresh", env, "-p", "out", "fresh.json")
    forked = run_chain(tmp_path, nb, "forked", dict(env, **{kernels.SERVER_ENV: server["socket"]}),
                       "-p", "out", "forked.json")
    assert "afresh" not in fresh.stderr and "forked by the kernel server" not in fresh.stderr
    assert "forked by the kernel server" in forked.stderr
    a = json.loads((tmp_path / "fresh.json").read_text())
    b = json.loads((tmp_path / "forked.json").read_text())
    assert b["ppid"] == server["pid"] and a["ppid"] != server["pid"]
    # the kernel is its chain's: jupyter_client's launcher names the chain as its parent, so does the server
    assert a["jpy_parent_pid"] != b["jpy_parent_pid"] and b["jpy_parent_pid"] is not None
    for key in ("pid", "ppid", "jpy_parent_pid"):
        a.pop(key), b.pop(key)
    assert b["env"]["PROBE_VAR"] == "x"
    assert kernels.SERVER_ENV not in b["env"]
    assert a == b
    assert a["plots imported"] is False
    assert ("inline" in a["backend"]) == (mplbackend is None)
    for name in ("fresh", "forked"):        # the inline figure and the streams reach the executed copy
        cell = nbformat.read(tmp_path / f"{name}.ipynb", as_version=4).cells[-1]
        assert any("image/png" in o.get("data", {}) for o in cell.outputs) == (mplbackend is None), name
        text = "".join(o.get("text", "") for o in cell.outputs)
        assert "to stdout" in text and "to stderr" in text, name


def test_the_server_counts_each_kernels_cpu(tmp_path, server):
    nb = notebook(tmp_path / "busy.ipynb", "import time\nt = time.process_time()\nwhile time.process_time() - t < 0.5: pass\n"
                  "import os, json\njson.dump(os.getpid(), open(out, 'w'))")
    run_chain(tmp_path, nb, "busy", base_env(**{kernels.SERVER_ENV: server["socket"]}), "-p", "out", "pid.json")
    pid = json.loads((tmp_path / "pid.json").read_text())
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline:
        usage = kernels.ask(server["socket"], "usage")
        if str(pid) in usage["usage"]:
            break
        time.sleep(0.1)
    user, system = usage["usage"][str(pid)]
    assert user + system >= 0.5              # the busy loop alone


def test_a_changed_package_is_not_served(tmp_path):
    """A server that imported a copy of the package refuses once a module of it changes; the chain
    then starts a kernel afresh, with the changed code."""
    src = tmp_path / "src"
    shutil.copytree(REPO_ROOT / "src" / "cmoffset", src / "cmoffset",
                    ignore=shutil.ignore_patterns("__pycache__"))
    env = base_env(PYTHONPATH=str(src))
    handle = kernels.start_server(owner=os.getpid(), environ=env)
    try:
        code = "import cmoffset.frames as f, json\njson.dump(getattr(f, 'EDITED', None), open(out, 'w'))"
        nb = notebook(tmp_path / "which.ipynb", code)
        first = run_chain(tmp_path, nb, "before", env, "-p", "out", "before.json")
        assert "forked by the kernel server" in first.stderr
        assert json.loads((tmp_path / "before.json").read_text()) is None
        frames = src / "cmoffset" / "frames.py"
        frames.write_text(frames.read_text() + "\nEDITED = 'yes'\n")
        second = run_chain(tmp_path, nb, "after", env, "-p", "out", "after.json")
        assert "a kernel afresh" in second.stderr and "the package changed" in second.stderr
        assert "frames.py" in second.stderr
        assert json.loads((tmp_path / "after.json").read_text()) == "yes"
    finally:
        kernels.stop_server(handle, environ=env)
    assert not Path(handle["dir"]).exists()


def test_a_request_from_another_copy_of_the_package_is_not_served(tmp_path, server):
    src = tmp_path / "src"
    shutil.copytree(REPO_ROOT / "src" / "cmoffset", src / "cmoffset", ignore=shutil.ignore_patterns("__pycache__"))
    nb = notebook(tmp_path / "n.ipynb", "import cmoffset, json\njson.dump(cmoffset.__file__, open(out, 'w'))")
    proc = run_chain(tmp_path, nb, "copy", base_env(PYTHONPATH=str(src), **{kernels.SERVER_ENV: server["socket"]}),
                     "-p", "out", "f.json")
    # PYTHONPATH is read when the interpreter starts: the start-up environment differs first
    assert "another start-up environment (PYTHONPATH differ" in proc.stderr
    assert json.loads((tmp_path / "f.json").read_text()).startswith(str(src))


def test_no_server_there_means_a_kernel_afresh(tmp_path):
    nb = notebook(tmp_path / "n.ipynb", "import json\njson.dump(1, open(out, 'w'))")
    proc = run_chain(tmp_path, nb, "none", base_env(**{kernels.SERVER_ENV: str(tmp_path / "no.sock")}),
                     "-p", "out", "f.json")
    assert "a kernel afresh: no kernel from the server" in proc.stderr
    assert json.loads((tmp_path / "f.json").read_text()) == 1


def pid_written(pid_file, proc):
    """The pid a running notebook wrote to ``pid_file`` (its first cell), once it is there."""
    deadline = time.monotonic() + 120
    while not pid_file.exists() or not pid_file.read_text():
        assert time.monotonic() < deadline and proc.poll() is None, "the notebook did not start"
        time.sleep(0.1)
    time.sleep(0.2)                          # json.dump has closed the file
    return json.loads(pid_file.read_text())


def _gone(pid, within_s):
    deadline = time.monotonic() + within_s
    while time.monotonic() < deadline:
        if not kernels._alive(pid):
            return True
        time.sleep(0.05)
    return False


def test_a_forked_kernel_ends_with_its_chain_killed(tmp_path, server):
    nb = notebook(tmp_path / "slow.ipynb", "import os, json, time\njson.dump(os.getpid(), open(out, 'w'))\ntime.sleep(600)")
    proc = subprocess.Popen([sys.executable, "-m", "cmoffset.workflow.chain", "notebook", nb,
                             str(tmp_path / "slow.out.ipynb"), str(tmp_path / "slow.log"), "-p", "out", "pid.json"],
                            env=base_env(**{kernels.SERVER_ENV: server["socket"]}), cwd=tmp_path,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    kernel = pid_written(tmp_path / "pid.json", proc)
    assert kernels._alive(kernel)
    proc.send_signal(signal.SIGKILL)           # no finally: the kernel must notice on its own
    proc.wait()
    assert _gone(kernel, 5 * kernels.POLL_S + 2)


def test_a_request_from_another_startup_environment_is_not_served(tmp_path, server):
    nb = notebook(tmp_path / "n.ipynb", "import sys, json\njson.dump(sys.flags.dont_write_bytecode, open(out, 'w'))")
    env = base_env(**{kernels.SERVER_ENV: server["socket"]})
    env["PYTHONDONTWRITEBYTECODE"] = "" if env.get("PYTHONDONTWRITEBYTECODE") else "1"
    proc = run_chain(tmp_path, nb, "env", env, "-p", "out", "f.json")
    assert "another start-up environment (PYTHONDONTWRITEBYTECODE differ" in proc.stderr
    assert json.loads((tmp_path / "f.json").read_text()) == int(bool(env["PYTHONDONTWRITEBYTECODE"]))


def test_the_server_ends_with_its_owner(tmp_path):
    owner = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(600)"])
    log = tmp_path / "server.log"
    handle = kernels.start_server(owner=owner.pid, environ=base_env(), log_file=log)
    try:
        kernels.ask(handle["socket"], "usage", timeout=120)     # it serves
        owner.kill()
        owner.wait()
        handle["process"].wait(timeout=10 * kernels.POLL_S + 5)
        assert handle["process"].returncode == 0
        assert not Path(handle["dir"]).exists()                 # no socket or folder left behind
        assert "stopped; 0 processes forked" in log.read_text()
    finally:
        kernels.stop_server(handle, environ={})


def test_preloading_leaves_the_kernel_alone():
    """What the server imports must not act on the kernel: no module of KERNEL_BOUND, no backend
    chosen, no font file opened (a forked process would share its offset with the others)."""
    code = ("import sys, json, matplotlib\n"
            "from cmoffset.workflow import kernels\nkernels.preload()\n"
            "from matplotlib import font_manager\n"
            "print(json.dumps({'bound': [m for m in kernels.KERNEL_BOUND if m in sys.modules],\n"
            "  'backend': matplotlib.rcParams._get_backend_or_none(),\n"
            "  'fonts': font_manager.get_font.cache_info().currsize if hasattr(font_manager.get_font, 'cache_info') else\n"
            "           font_manager._get_font.cache_info().currsize}))")
    env = base_env()
    env.pop("MPLBACKEND", None)
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    assert json.loads(out.stdout.strip().splitlines()[-1]) == {"bound": [], "backend": None, "fonts": 0}


def run_warm(tmp_path, env, *argv):
    return subprocess.run([sys.executable, "-m", "cmoffset.workflow.warm", *argv], env=env, cwd=tmp_path,
                          capture_output=True, text=True, timeout=300)


def test_warm_runs_the_chain_in_a_fork_and_hands_back_its_exit_status(tmp_path, server):
    ok = notebook(tmp_path / "ok.ipynb", "import os, json\njson.dump([os.getpid(), os.getppid()], open(out, 'w'))")
    bad = notebook(tmp_path / "bad.ipynb", "raise ValueError('the reason')")
    env = base_env(**{kernels.SERVER_ENV: server["socket"]})
    done = run_warm(tmp_path, env, "cmoffset.workflow.chain", "notebook", ok, str(tmp_path / "ok.out.ipynb"),
                    str(tmp_path / "ok.log"), "-p", "out", "pids.json")
    assert done.returncode == 0, done.stderr[-2000:]
    assert "forked by the kernel server" in done.stderr       # the chain's log reaches our stderr
    kernel_pid, kernel_parent = json.loads((tmp_path / "pids.json").read_text())
    assert kernel_parent == server["pid"]
    failed = run_warm(tmp_path, env, "cmoffset.workflow.chain", "notebook", bad, str(tmp_path / "bad.out.ipynb"),
                      str(tmp_path / "bad.log"))
    assert failed.returncode == 1
    assert "step 1 (notebook bad.ipynb) failed" in failed.stderr
    assert "the reason" in (tmp_path / "bad.log").read_text()
    usage = kernels.ask(server["socket"], "usage")
    assert str(kernel_pid) in usage["usage"] or kernel_pid in usage["running"]


def test_warm_without_a_server_or_refused_runs_here(tmp_path, server):
    nb = notebook(tmp_path / "n.ipynb", "import os, json\njson.dump(os.getppid(), open(out, 'w'))")
    argv = ("cmoffset.workflow.chain", "notebook", nb, str(tmp_path / "o.ipynb"), str(tmp_path / "l.log"), "-p", "out")
    alone = run_warm(tmp_path, base_env(), *argv, "alone.json")
    assert alone.returncode == 0 and "kernel server" not in alone.stderr
    env = base_env(**{kernels.SERVER_ENV: server["socket"]})
    env["PYTHONHASHSEED"] = "12345"                           # a start-up variable the server did not have
    refused = run_warm(tmp_path, env, *argv, "refused.json")
    assert refused.returncode == 0
    assert "cmoffset.workflow.chain runs here, not in the kernel server" in refused.stderr
    assert "PYTHONHASHSEED" in refused.stderr
    for name in ("alone.json", "refused.json"):                # a kernel of its own, not the server's
        assert json.loads((tmp_path / name).read_text()) != server["pid"]
    bad = run_warm(tmp_path, env, "cmoffset.workflow.cli", "no-such-step")
    assert bad.returncode == 2                                 # argparse's exit status, run here


def test_warm_refuses_a_module_it_does_not_run(tmp_path, server):
    env = base_env(**{kernels.SERVER_ENV: server["socket"]})
    proc = run_warm(tmp_path, env, "json.tool", "--help")
    assert proc.returncode == 0
    assert "'json.tool' is not one of the commands it runs" in proc.stderr


def test_a_forked_command_ends_with_its_launcher_killed(tmp_path, server):
    nb = notebook(tmp_path / "slow.ipynb", "import os, json, time\njson.dump(os.getpid(), open(out, 'w'))\ntime.sleep(600)")
    proc = subprocess.Popen([sys.executable, "-m", "cmoffset.workflow.warm", "cmoffset.workflow.chain", "notebook", nb,
                             str(tmp_path / "slow.out.ipynb"), str(tmp_path / "slow.log"), "-p", "out", "pid.json"],
                            env=base_env(**{kernels.SERVER_ENV: server["socket"]}), cwd=tmp_path,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    kernel = pid_written(tmp_path / "pid.json", proc)
    running = kernels.ask(server["socket"], "usage")["running"]
    assert kernel in running and len(running) >= 2            # the chain's process and its kernel
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    for pid in running:
        assert _gone(pid, 10 * kernels.POLL_S + 2), pid



def test_a_forked_command_runs_its_exit_handlers(tmp_path):
    """As at an interpreter's exit, what a command registered with atexit runs before its exit
    status is handed back (the fork itself ends with os._exit)."""
    (tmp_path / "probe_exit.py").write_text(
        "import atexit, sys\n"
        "def main(argv):\n"
        "    atexit.register(lambda: open(argv[0], 'w').write('done'))\n"
        "    import os\n"
        "    os.write(1, f'to stdout {sys.argv[1:] == argv}\\n'.encode())   # fd 1: the requester's\n"
        "    return 3\n")
    marker, out = tmp_path / "atexit.txt", tmp_path / "out.txt"
    ours, theirs = socket.socketpair()
    with open(out, "w") as stream:
        request = {"module": "probe_exit", "argv": [str(marker)], "pid": os.getpid(), "cwd": str(tmp_path),
                   "env": base_env(), "path0": str(tmp_path)}
        pid = os.fork()
        if pid == 0:
            code = 1
            try:
                ours.close()
                code = kernels._become_command(theirs, request, [os.dup(stream.fileno()), os.dup(stream.fileno())])
            finally:
                os._exit(code)
    theirs.close()
    reply, _ = kernels._receive(ours)
    _, status = os.waitpid(pid, 0)
    assert reply == {"exit": 3} and os.waitstatus_to_exitcode(status) == 3
    assert marker.read_text() == "done"
    assert out.read_text() == "to stdout True\n"
