"""``lanepilot view`` and ``lanepilot run --view``: what the car sees, live, in a browser.

One process serves the page (``server``) and, unless a renderer already runs on the car's bus,
renders the frames itself (``renderer``): on the car that is the whole view; on a laptop joining with
``--connect`` and the ``viewer`` certificate, ``--no-render`` leaves rendering to the car (start it
there with ``lanepilot run --view`` or ``lanepilot view``), so only JPEGs cross the network. It binds
to loopback unless ``--host`` says otherwise.
"""

from __future__ import annotations

import argparse
import contextlib
import logging
import threading
from collections.abc import Iterator

from lanepilot.launch.runhooks import companion_config, companion_process, config_timeout, extend_run
from lanepilot.tools.health import pipeline_rates
from lanepilot.tools.toolbus import add_remote_flags, open_tool_session

log = logging.getLogger("view")

DEFAULT_PORT = 8088
RENDERER_TOKEN = "view-renderer"


def _renderer_running(session: object, vehicle: str) -> bool:
    from lanepilot.bus.topics import alive_key

    replies = session.liveliness().get(alive_key(vehicle, RENDERER_TOKEN), timeout=1.0)  # type: ignore[attr-defined]
    return any(r.ok is not None for r in replies)


def cmd_view(args: argparse.Namespace) -> int:
    from lanepilot.base.lifecycle import StopFlag, die_with_parent
    from lanepilot.base.options import config_from_args
    from lanepilot.bus.topics import alive_key
    from lanepilot.tools.view.renderer import Renderer
    from lanepilot.tools.view.server import ViewServer, ViewState

    die_with_parent()
    stop = StopFlag()
    config = config_from_args(args)
    with open_tool_session(args, config, timeout_s=args.connect_timeout) as session:
        renderer = token = None
        if not args.no_render and not _renderer_running(session, config.vehicle):
            renderer = Renderer(session, config)
            token = session.liveliness().declare_token(alive_key(config.vehicle, RENDERER_TOKEN))
        state = ViewState(session, config.vehicle, pipeline_rates(config.capture.fps))
        server = ViewServer((args.host, args.port), state)
        thread = threading.Thread(target=server.serve_forever, name="http", daemon=True)
        thread.start()
        host, port = server.server_address[:2]
        log.info("web view on http://%s:%d/ (%s)", host, port,
                 "rendering here" if renderer else "frames rendered on the car")
        try:
            stop.wait(None)
        finally:
            server.shutdown()
            server.server_close()
            state.close()
            if token is not None:
                token.undeclare()
            if renderer is not None:
                renderer.close()
    return 0


def _view_flags(parser: argparse.ArgumentParser, run: bool) -> None:
    prefix = "view-" if run else ""
    if run:
        parser.add_argument("--view", action="store_true", help="serve the live web view during the run")
    parser.add_argument(f"--{prefix}host", default="127.0.0.1",
                        help="address the web view binds to (default loopback; 0.0.0.0 for every interface)")
    parser.add_argument(f"--{prefix}port", type=int, default=DEFAULT_PORT, help="web view port")


@contextlib.contextmanager
def _run_view(args: argparse.Namespace) -> Iterator[None]:
    if not args.view:
        yield
        return
    from lanepilot.base.config import ConfigError

    if getattr(args, "in_process", False):
        raise ConfigError("--view needs the stages on the bus; it does not work with --in-process")
    with companion_config(args) as config_json:
        argv = ["view", "--config-json", str(config_json), "--host", args.view_host, "--port", str(args.view_port),
                "--connect-timeout", str(config_timeout(args))]
        with companion_process(argv, "web view"):
            yield


def register(sub: argparse._SubParsersAction) -> None:
    from lanepilot.base.options import add_config_flags

    view = sub.add_parser("view", help="live web view of a running car: camera with overlays, edges, positions")
    add_config_flags(view)
    add_remote_flags(view)
    _view_flags(view, run=False)
    view.add_argument("--no-render", action="store_true",
                      help="only serve frames the car renders (lanepilot run --view there)")
    view.add_argument("--connect-timeout", type=float, default=5.0, help=argparse.SUPPRESS)
    view.set_defaults(func=cmd_view)
    extend_run(sub, lambda run: _view_flags(run, run=True), _run_view)
