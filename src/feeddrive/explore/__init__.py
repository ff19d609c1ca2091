"""The explorer layer: the integrated design in the browser (Panel).

``state`` holds the page's logic without a browser (the session, its undo history and URL
query, and what one change computes); ``app`` is the Panel page and its server. Panel is the
``explore`` extra: ``pip install feeddrive[explore]``. See docs/explore.md.
"""

from __future__ import annotations

from typing import Any

from .state import SLIDERS, Session, Snapshot, from_query, snapshot

__all__ = ["SLIDERS", "Session", "Snapshot", "explore", "from_query", "snapshot"]


def explore(design, query: dict[str, str] | None = None) -> Any:
    """The explorer page of ``design`` as a Panel object: show it in a notebook, or
    ``.servable()`` it. ``query`` opens it at a design (``{"controller.kp": "170"}``)."""
    from .app import Explorer

    return Explorer(design, query).layout
