"""``ehsd serve``: the interactive tuner in the browser (an outer layer, like the report).

:func:`ehsd.serve.app.create_app` builds the ASGI application; :mod:`ehsd.serve.api` holds
what each request computes.
"""

__all__: list[str] = []
