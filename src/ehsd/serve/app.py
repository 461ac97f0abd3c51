"""The interactive tuner as an ASGI application (starlette), served by ``ehsd serve``.

The page and its plotting library come from ehsd itself (``static/``, and plotly.js from
the plotly package): nothing is fetched from outside.  Every response carries a strict
Content-Security-Policy (no inline script, no eval), the API validates every request
(:mod:`ehsd.serve.api`) and answers a bad one with HTTP 4xx and ``{"error": "one line"}``;
the server reads no file but the configuration it was started with and writes none (an
export is a download).  Computations run one at a time in a worker thread: a design
request that waited while a newer one arrived is answered ``409 superseded`` without being
computed (per page: the header ``X-Ehsd-Client`` names it).
"""

from __future__ import annotations

import json
import math
import threading
from collections.abc import Awaitable, Callable
from pathlib import Path
from typing import Any

from starlette.applications import Starlette
from starlette.concurrency import run_in_threadpool
from starlette.requests import Request
from starlette.responses import FileResponse, JSONResponse, Response
from starlette.routing import Route

from ehsd.config.document import Config
from ehsd.errors import EhsdError, ParameterError
from ehsd.serve.api import MAX_BODY, RequestError, Session
from ehsd.serve.quantities import quantity

__all__ = ["CSP", "create_app", "plotly_js"]

STATIC = Path(__file__).resolve().parent / "static"

#: The page's Content-Security-Policy: its own scripts only, nothing fetched from elsewhere.
#: Styles may be inline because plotly.js injects its stylesheet at run time (plotly 7.3's
#: bundle does, 7.2's did not; plotly.js issues #2355 and #7543): a strict ``style-src
#: 'self'`` blocks it and breaks the plot's modebar, and the browser test fails on it.
CSP = (
    "default-src 'self'; script-src 'self'; style-src 'self' 'unsafe-inline'; "
    "img-src 'self' data:; "
    "connect-src 'self'; object-src 'none'; base-uri 'none'; frame-ancestors 'none'; "
    "form-action 'none'"
)

_HEADERS = {
    "Content-Security-Policy": CSP,
    "X-Content-Type-Options": "nosniff",
    "X-Frame-Options": "DENY",
    "Referrer-Policy": "no-referrer",
    "Cache-Control": "no-store",
}


def plotly_js() -> Path:
    """plotly.js as the plotly package ships it (served locally, never from a CDN)."""
    import plotly

    return Path(plotly.__file__).resolve().parent / "package_data" / "plotly.min.js"


def _json(data: Any, status: int = 200) -> JSONResponse:
    def clean(v: Any) -> Any:
        if isinstance(v, float) and not math.isfinite(v):
            return None
        if isinstance(v, dict):
            return {k: clean(x) for k, x in v.items()}
        if isinstance(v, (list, tuple)):
            return [clean(x) for x in v]
        return v

    return JSONResponse(clean(data), status_code=status, headers=_HEADERS)


def _error(message: str, status: int = 400, key: str | None = None) -> JSONResponse:
    """``{"error": "one line"}``, with ``"key"``: the field it is about, when known."""
    body = {"error": " ".join(str(message).split())}
    if key is not None:
        body["key"] = key
    return _json(body, status)


def create_app(config: Config | None = None) -> Starlette:
    """The application for ``config`` (default: the paper's drive and link).

    Examples
    --------
    >>> app = create_app()
    >>> sorted(r.path for r in app.routes)[:3]
    ['/', '/api/choose', '/api/design']
    """
    session = Session(config or Config())
    compute = threading.Lock()  # one computation at a time: 2 cores, numba's threads

    async def body_of(request: Request) -> Any:
        raw = await request.body()
        if len(raw) > MAX_BODY:
            raise RequestError(f"body: {len(raw)} bytes: expected at most {MAX_BODY}", 413)
        if not raw:
            return {}
        try:
            return json.loads(raw, parse_constant=_refuse_constant)
        except (ValueError, RecursionError) as exc:
            raise RequestError(f"body: not JSON ({str(exc).splitlines()[0]})") from None

    def endpoint(
        work: Callable[[Any], Any], *, supersede: bool = False
    ) -> Callable[[Request], Awaitable[Response]]:
        async def handler(request: Request) -> Response:
            try:
                body = await body_of(request)
                client = request.headers.get("x-ehsd-client") if supersede else None
                if client is not None and not (0 < len(client) <= 64 and client.isprintable()):
                    raise RequestError("X-Ehsd-Client: expected 1 to 64 printable characters")
                ticket = session.ticket(client)

                def run() -> Any:
                    with compute:
                        if session.superseded(client, ticket):
                            raise RequestError("superseded", 409)
                        return work(body)

                return _json(await run_in_threadpool(run))
            except RequestError as exc:
                return _error(str(exc), exc.status, exc.key)
            except ParameterError as exc:
                return _error(str(exc), 400, exc.key)
            except EhsdError as exc:
                return _error(str(exc), 400)

        return handler

    async def index(request: Request) -> Response:
        return FileResponse(STATIC / "index.html", headers=_HEADERS, media_type="text/html")

    async def static(request: Request) -> Response:
        name = request.path_params["name"]
        if name == "plotly.min.js":
            return FileResponse(plotly_js(), headers=_HEADERS, media_type="text/javascript")
        if name not in _STATIC_FILES:
            return _error(f"/static/{name}: not found", 404)
        media = {"js": "text/javascript", "css": "text/css", "html": "text/html"}
        return FileResponse(
            STATIC / name, headers=_HEADERS, media_type=media[name.rsplit(".", 1)[-1]]
        )

    async def setup(request: Request) -> Response:
        return _json(session.setup())

    routes = [
        Route("/", index),
        Route("/static/{name}", static),
        Route("/api/setup", setup),
        Route(
            "/api/design",
            endpoint(lambda b: session.design(session.parse(b)), supersede=True),
            methods=["POST"],
        ),
        Route(
            "/api/map",
            endpoint(lambda b: session.map(session.parse(_only(b, _MAP_KEYS)), b)),
            methods=["POST"],
        ),
        Route("/api/tune", endpoint(lambda b: session.tune(session.parse(b))), methods=["POST"]),
        Route(
            "/api/choose",
            endpoint(lambda b: session.choose(session.parse(_only(b, _CHOOSE_KEYS)), b)),
            methods=["POST"],
        ),
        Route(
            "/api/export", endpoint(lambda b: session.export(session.parse(b))), methods=["POST"]
        ),
        Route(
            "/api/quantity",
            endpoint(lambda b: quantity(_only(b, _QUANTITY_KEYS))),
            methods=["POST"],
        ),
    ]
    app = Starlette(routes=routes)

    async def not_found(request: Request, exc: Exception) -> Response:
        return _error(f"{request.url.path}: not found", 404)

    async def not_allowed(request: Request, exc: Exception) -> Response:
        return _error(f"{request.method} {request.url.path}: method not allowed", 405)

    app.add_exception_handler(404, not_found)
    app.add_exception_handler(405, not_allowed)
    return app


_STATIC_FILES = ("app.js", "app.css")
_MAP_KEYS = ("drive", "physical", "step", "band", "reversal_tol", "T_in", "map_k", "map_T")
_QUANTITY_KEYS = ("key", "value", "kind")
_CHOOSE_KEYS = ("drive", "physical", "step", "band", "reversal_tol", "constraints", "kinds")


def _only(body: Any, keys: tuple[str, ...]) -> Any:
    """The body with only ``keys`` (and an error for any other)."""
    if not isinstance(body, dict):
        raise RequestError("body: expected an object")
    for key in body:
        if key not in keys:
            raise RequestError(f"{key}: unknown key; expected one of {', '.join(keys)}")
    return body


def _refuse_constant(name: str) -> float:
    raise RequestError(f"body: {name} is not a number JSON allows")
