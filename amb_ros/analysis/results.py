"""The analyses' results: small dataclasses that print as JSON.

Every analysis that returns more than one array returns a dataclass deriving from
``Result``; its ``to_dict()`` is what ``amb-analyze ... --json`` prints (plain floats,
lists and dicts: ``plain``).
"""
from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any

import numpy as np


def plain(o: Any) -> Any:
    """``o`` with every numpy array, numpy scalar, complex and ``Result`` made plain.

    Parameters
    ----------
    o : object
        A value, or dicts, lists and tuples of them.

    Returns
    -------
    object
        The same structure of dicts, lists, floats, ints, bools, strings and None (a
        complex number as [re, im]); what ``json.dumps`` takes.
    """
    if isinstance(o, Result):
        return o.to_dict()
    if isinstance(o, dict):
        return {k: plain(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [plain(v) for v in o]
    if isinstance(o, np.ndarray):
        return plain(o.tolist())
    if isinstance(o, (np.floating, np.integer, np.bool_)):
        return o.item()
    if isinstance(o, (complex, np.complexfloating)):
        return [float(o.real), float(o.imag)]
    return o


@dataclass
class Result:
    """The base of the analyses' results."""

    def to_dict(self) -> dict:
        """The result's fields by name, made plain (``plain``).

        Returns
        -------
        dict
        """
        return {f.name: plain(getattr(self, f.name)) for f in fields(self)}
