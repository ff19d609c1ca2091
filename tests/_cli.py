"""The command line run in the test process: what ``python -m feeddrive.cli ARGS`` does, without
a new interpreter per call (its imports alone take 1.5-3 s here).

``run_cli`` calls :func:`feeddrive.cli.main`, the console script's own entry (its exit codes
and one-line errors included), with ``sys.argv`` and the working folder set as for a
subprocess (and the terminal width the tests' subprocesses were given), stdout and stderr
captured; the environment is restored after. It returns what :func:`subprocess.run`
returns, so a test reads ``returncode``, ``stdout`` and ``stderr`` either way. An exception
that escapes ``main`` is what a subprocess shows as a traceback on stderr and exit code 1, and
that is what the result holds. Tests of what only a process has (signals, a killed sweep,
forked workers, the installed entry point) keep ``subprocess``.
"""

from __future__ import annotations

import contextlib
import io
import os
import subprocess
import sys
import traceback

from feeddrive.cli import main

__all__ = ["run_cli"]


def run_cli(*args, cwd=None) -> subprocess.CompletedProcess:
    """``feeddrive ARGS`` in this process, in the folder ``cwd`` (as :func:`subprocess.run`'s),
    with COLUMNS=200 unless the environment sets it."""
    argv = ["feeddrive", *map(str, args)]
    out, err = io.StringIO(), io.StringIO()
    saved_argv, saved_cwd, saved_env = sys.argv, os.getcwd(), dict(os.environ)
    code = 0
    try:
        sys.argv = argv
        os.environ.setdefault("COLUMNS", "200")
        if cwd is not None:
            os.chdir(cwd)
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                main()
            except SystemExit as done:  # sys.exit(n), or sys.exit("message"): exit code 1
                if done.code is None or isinstance(done.code, int):
                    code = done.code or 0
                else:
                    print(done.code, file=sys.stderr)
                    code = 1
            except Exception:  # a subprocess would print it and exit 1
                traceback.print_exc()
                code = 1
    finally:
        sys.argv = saved_argv
        os.chdir(saved_cwd)
        os.environ.clear()
        os.environ.update(saved_env)
    return subprocess.CompletedProcess(argv, code, out.getvalue(), err.getvalue())
