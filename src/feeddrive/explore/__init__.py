"""The explorer layer: the integrated design in the browser (Panel).

``state`` holds the page's logic without a browser (the session, its undo history and URL
query, and what one change computes); ``app`` is the Panel page and its server. Panel is the
``explore`` extra: ``pip install feeddrive[explore]``. See docs/explore.md.
"""

from __future__ import annotations

from typing import Any

__all__ = ["explore"]  # the page's logic is explore.state; nothing heavy loads with the package


def explore(design, query: dict[str, str] | None = None) -> Any:
    """The explorer page of a design, for a notebook (docs/explore.md).

    Parameters
    ----------
    design : Design
        The design to start from.
    query : dict of str to str, optional
        Values to open the page at, as a URL query gives them: dotted key to value, units
        allowed (``{"controller.kp": "170", "screw.lead": "16 mm"}``).

    Returns
    -------
    panel.Row
        The page: show it in a notebook, or ``.servable()`` it. Panel is imported here.
    """
    from .app import Explorer

    return Explorer(design, query).layout
