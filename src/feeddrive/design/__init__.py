"""The design layer: the file schema, TOML files and ``--set``, units at the edge, batches.

Everything past this layer sees SI floats (docs/design-file.md).
"""

from .batch import Batch, designs_batch, make_batch
from .files import load_design, parse_assignment, parse_design, with_values
from .schema import Design, design_keys, key_info

__all__ = [
    "Batch",
    "Design",
    "design_keys",
    "designs_batch",
    "key_info",
    "load_design",
    "make_batch",
    "parse_assignment",
    "parse_design",
    "with_values",
]
