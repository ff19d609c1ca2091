"""The explorer layer: the integrated design in the browser (Panel).

``state`` holds the page's logic without a browser (the session, its undo history and URL
query, what one change computes, the design map and a front's designs); ``views`` the Bokeh
figures, ``circle`` the circular test on demand, and ``app`` the Panel page and its server. Panel is the
``explore`` extra: ``pip install feeddrive[explore]``. See docs/explore.md.
"""

from __future__ import annotations

from typing import Any

__all__ = ["explore"]  # the page's logic is explore.state; nothing heavy loads with the package


def explore(design, query: dict[str, str] | None = None, *, y_design=None, front=None) -> Any:
    """The explorer page of a design, for a notebook (docs/explore.md).

    Parameters
    ----------
    design : Design
        The design to start from.
    query : dict of str to str, optional
        Values to open the page at, as a URL query gives them: dotted key to value, units
        allowed (``{"controller.kp": "170", "screw.lead": "16 mm"}``).
    y_design : Design, optional
        The y axis of the circular test; the explored design itself when None.
    front : str, Path or xarray.Dataset, optional
        An optimisation front (``feeddrive optimize``'s ``front.nc``, or its Dataset) whose
        designs a click moves the page to.

    Returns
    -------
    panel.Row
        The page: show it in a notebook, or ``.servable()`` it. Panel is imported here.
    """
    from .app import Explorer
    from .state import load_front

    if front is not None and not hasattr(front, "data_vars"):
        front = load_front(front)
    return Explorer(design, query, y_design=y_design, front=front).layout
