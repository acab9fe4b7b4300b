"""``python -m cmoffset.workflow.warm MODULE ARGS...``: ``python -m MODULE ARGS...``, its imports done.

Where this Snakemake run has a kernel server (:mod:`.kernels`), the server runs the command in a
process it forks (numpy, scipy, xarray, papermill and the library already imported) in this
process's folder, environment and standard output and error, and this process waits for its
exit status. Where there is none, or the server refuses (the package changed since it started,
another interpreter or start-up environment: the reason is printed), the command runs here, as
``python -m MODULE`` would. The workflow runs the event and aggregate chains
(:mod:`.chain`) and the fetch step (:mod:`.cli`) this way; nothing else changes, so a command
line copied from a log without the prefix runs the same.

This module imports nothing heavy: it is the part of each job that always starts afresh.
"""

from __future__ import annotations

import runpy
import sys


def main(argv: list[str] | None = None) -> int:
    """Run ``MODULE ARGS...`` (see the module docstring).

    Parameters
    ----------
    argv : list of str, optional
        ``[MODULE, *ARGS]`` (default: ``sys.argv[1:]``).

    Returns
    -------
    int
        The command's exit status (2 when MODULE is missing).
    """
    argv = sys.argv[1:] if argv is None else list(argv)
    if not argv:
        print("usage: python -m cmoffset.workflow.warm MODULE [ARGS...]", file=sys.stderr)
        return 2
    module, args = argv[0], argv[1:]
    from cmoffset.workflow import kernels

    sock = kernels.server_socket()
    if sock is not None:
        try:
            return kernels.run_in_server(sock, module, args)
        except kernels.KernelServerError as exc:
            print(f"cmoffset: {module} runs here, not in the kernel server: {exc}", file=sys.stderr)
    sys.argv = [module, *args]
    try:
        runpy.run_module(module, run_name="__main__", alter_sys=True)
    except SystemExit as exc:
        return exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
