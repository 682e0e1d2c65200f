"""Companions of ``lanepilot run``: tools that add a flag to ``run`` and live for the length of a run.

Recording (``--record``) and the web view (``--view``) are separate tools, but a user wants them
started with the pipeline and stopped after it. Each tool's ``register`` calls ``extend_run`` with its
flags and a context manager; the run command then runs inside every companion's context, so
``cli.py`` and the launcher stay unaware of them.
"""

from __future__ import annotations

import argparse
import contextlib
import logging
import os
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

from lanepilot.base.lifecycle import PARENT_ENV

log = logging.getLogger(__name__)

COMPANION_DRAIN_S = 0.5

Companion = Callable[[argparse.Namespace], contextlib.AbstractContextManager[Any]]


def extend_run(sub: argparse._SubParsersAction, add_flags: Callable[[argparse.ArgumentParser], None],
               companion: Companion) -> None:
    """Add flags to the ``run`` subcommand and run it inside ``companion(args)``."""
    run = sub.choices["run"]
    add_flags(run)
    inner = run.get_default("func")

    def func(args: argparse.Namespace) -> int:
        with companion(args):
            return int(inner(args) or 0)

    run.set_defaults(func=func)


def config_timeout(args: argparse.Namespace) -> float:
    """How long a companion may wait for the run's hub: the launcher's own start timeout."""
    from lanepilot.base.options import config_from_args

    return config_from_args(args).launcher.start_timeout_s


@contextlib.contextmanager
def companion_config(args: argparse.Namespace) -> Iterator[Path]:
    """The run's effective config as a JSON file, so a companion joins the same bus with the same values."""
    from lanepilot.base.options import config_from_args

    with config_file(config_from_args(args)) as path:
        yield path


@contextlib.contextmanager
def config_file(config: Any) -> Iterator[Path]:
    """``config`` as a JSON file for the length of the block (a companion's ``--config-json``)."""
    from lanepilot.base.config import dumps_json

    with tempfile.NamedTemporaryFile("w", prefix="lanepilot-companion-", suffix=".json", delete=False) as f:
        f.write(dumps_json(config))
    path = Path(f.name)
    try:
        yield path
    finally:
        path.unlink(missing_ok=True)


@contextlib.contextmanager
def companion_process(argv: list[str], name: str, stop_timeout_s: float = 15.0,
                      drain_s: float = COMPANION_DRAIN_S) -> Iterator[subprocess.Popen[bytes]]:
    """``lanepilot ARGV`` as a child for the length of a run: its own process group (the terminal's
    Ctrl-C reaches only the launcher, so the companion sees the run's last messages), dying with us,
    and stopped with SIGTERM once the run is over and ``drain_s`` has let the last messages reach it
    (a recorder stopped at once lost the final frame's messages on a loaded machine)."""
    cmd = [sys.executable, "-m", "lanepilot.cli", *argv]
    proc = subprocess.Popen(cmd, env={**os.environ, PARENT_ENV: str(os.getpid())}, process_group=0)
    log.debug("%s started, pid %d", name, proc.pid)
    try:
        yield proc
    finally:
        if proc.poll() is None:
            time.sleep(drain_s)
            proc.send_signal(signal.SIGTERM)
        try:
            code = proc.wait(stop_timeout_s)
        except subprocess.TimeoutExpired:
            log.warning("%s did not stop in %.0f s; killing it", name, stop_timeout_s)
            proc.kill()
            code = proc.wait()
        if code not in (0, -signal.SIGTERM):
            log.warning("%s exited with code %d", name, code)
