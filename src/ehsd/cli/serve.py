"""``ehsd serve``: the interactive tuner, a local web application."""

from __future__ import annotations

import socket
import sys
from typing import Annotated

import typer

from ehsd.cli.app import command
from ehsd.cli.messages import fail
from ehsd.cli.options import ConfigArg, QuietOpt, configure

__all__ = ["serve"]

_EXAMPLES = """\
Examples:

\b
  ehsd serve                              # the paper's drive at http://127.0.0.1:8765/
  ehsd serve drive.toml --port 9000 --open
  ehsd serve --host 0.0.0.0               # other machines may connect (a warning)
"""

#: The hosts that only this machine reaches.
LOOPBACK = ("127.0.0.1", "localhost", "::1")


@command("serve", epilog=_EXAMPLES)
def serve(
    config: ConfigArg = None,
    port: Annotated[
        int, typer.Option("--port", metavar="N", min=1, max=65535, help="TCP port.")
    ] = 8765,
    host: Annotated[
        str,
        typer.Option(
            "--host", metavar="HOST", help="Address to listen on (default: this machine only)."
        ),
    ] = "127.0.0.1",
    open_browser: Annotated[
        bool, typer.Option("--open", help="Open the page in the default browser.")
    ] = False,
    quiet: QuietOpt = False,
) -> None:
    """Serve the interactive tuner: every change of a setting shows the exact transient,
    its figures against the constraints and the design's place on the (k, T) map.

    The page and its plotting library are served by ehsd itself; nothing is fetched from
    outside, no file but CONFIG is read and none is written (exports are downloads).
    Ctrl-C stops the server.
    """
    import uvicorn

    from ehsd.serve.app import create_app

    cfg = configure(config)
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    with socket.socket(family, socket.SOCK_STREAM) as probe:
        probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # as uvicorn binds
        try:
            probe.bind((host, port))
        except OSError as exc:
            message = f"--port {port} on {host}: cannot listen ({exc.strerror}); try another --port"
            raise typer.Exit(fail(message, 2)) from None
    if host not in LOOPBACK:
        print(
            f"ehsd serve: warning: listening on {host}: other machines can reach the tuner",
            file=sys.stderr,
        )
    url = f"http://{'[' + host + ']' if ':' in host else host}:{port}/"
    print(f"ehsd serve: {url} (Ctrl-C stops)", flush=True)
    if open_browser:
        import webbrowser

        webbrowser.open(url)
    uvicorn.run(create_app(cfg), host=host, port=port, log_level="error" if quiet else "warning")
