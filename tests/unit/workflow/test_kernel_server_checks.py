"""What the kernel server checks before it forks (`cmoffset.workflow.kernels`), without a kernel."""

from __future__ import annotations

import sys
import types

from cmoffset.workflow import kernels


def test_package_sources_are_the_packages_python_files(tmp_path):
    mine = tmp_path / "a.py"
    mine.write_text("x = 1\n")
    other = tmp_path / "b.py"
    other.write_text("y = 1\n")
    modules = {"cmoffset.fake": types.SimpleNamespace(__file__=str(mine)),
               "numpy_fake": types.SimpleNamespace(__file__=str(other)),
               "cmoffset.ext": types.SimpleNamespace(__file__=str(tmp_path / "c.so")),
               "cmoffset.ns": types.SimpleNamespace(__file__=None)}
    recorded = kernels.package_sources(modules)
    assert list(recorded) == [str(mine)]
    assert kernels.changed_sources(recorded) == []
    mine.write_text("x = 2\n")
    assert kernels.changed_sources(recorded) == [str(mine)]
    mine.unlink()
    assert kernels.changed_sources(recorded) == [str(mine)]


def test_package_sources_of_this_process_cover_the_chain():
    recorded = kernels.package_sources()
    assert kernels.__file__ in recorded and all(p.endswith(".py") for p in recorded)


def test_refusal_names_what_differs():
    k = ["python3", ["/venv/bin/python", "-Xfrozen_modules=off"]]
    server = {"prefix": "/venv", "package": "/src/cmoffset", "kernel": k}
    same = dict(server)
    assert kernels.refusal(server, same, []) is None
    assert "another interpreter" in kernels.refusal(server, dict(same, prefix="/conda"), [])
    assert "another interpreter or kernel" in kernels.refusal(server, dict(same, kernel=["other", ["/venv/bin/python"]]), [])
    assert "another copy" in kernels.refusal(server, dict(same, package="/other/cmoffset"), [])
    why = kernels.refusal(server, same, [f"/src/cmoffset/m{i}.py" for i in range(7)])
    with_env = dict(server, env={"PYTHONHASHSEED": "0", "LANG": "C.UTF-8"})
    request = dict(same, env={"PYTHONHASHSEED": "0", "LANG": "C.UTF-8", "SNAKEMAKE_X": "1", "PATH": "/bin"})
    assert kernels.refusal(with_env, request, []) is None            # what the interpreter does not read
    request["env"] = {"PYTHONHASHSEED": "1", "LANG": "C.UTF-8", "OMP_NUM_THREADS": "1"}
    assert kernels.refusal(with_env, request, []) == \
        "another start-up environment (OMP_NUM_THREADS, PYTHONHASHSEED differ from the server's)"
    assert "changed" in why and "m0.py" in why and "m4.py" in why and "m5.py" not in why and "..." in why


def test_server_socket_from_the_environment():
    assert kernels.server_socket({}) is None
    assert kernels.server_socket({kernels.SERVER_ENV: ""}) is None
    assert kernels.server_socket({kernels.SERVER_ENV: "off"}) is None
    assert kernels.server_socket({kernels.SERVER_ENV: "/tmp/x/kernels.sock"}) == "/tmp/x/kernels.sock"


def test_off_starts_no_server():
    env = {kernels.SERVER_ENV: "off"}
    assert kernels.start_server(environ=env) is None
    assert env == {kernels.SERVER_ENV: "off"}


def test_a_zombie_is_not_alive():
    import os
    import time

    pid = os.fork()
    if pid == 0:
        os._exit(0)
    deadline = time.monotonic() + 5
    while kernels._alive(pid) and time.monotonic() < deadline:     # exited, not reaped: a zombie
        time.sleep(0.01)
    assert not kernels._alive(pid)
    os.waitpid(pid, 0)
    assert not kernels._alive(pid)
    assert kernels._alive(os.getpid())
    assert sys.platform.startswith("linux")


def test_kernel_command_of_the_projects_kernel():
    """``make venv`` installs the python3 kernel of this interpreter (its spec's options kept)."""
    command = kernels.kernel_command("python3")
    assert command[0] == sys.executable or __import__("os").path.realpath(command[0]) == __import__("os").path.realpath(sys.executable)
    assert "-m" not in command


def test_kernel_command_of_an_unknown_kernel():
    import pytest

    with pytest.raises(kernels.KernelServerError, match="no Jupyter kernel 'no-such-kernel'"):
        kernels.kernel_command("no-such-kernel")
