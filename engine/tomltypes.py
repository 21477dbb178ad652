"""Whether a TOML value fits a dataclass field's type annotation, and how an error names that type.

Used by :mod:`engine.jobtoml` to check a job file's keys against the fields of
:class:`~engine.jobspec.JobSpec` and its tables before the job is built.
"""

from __future__ import annotations

import types
import typing
from typing import Any


def type_name(tp: Any) -> str:
    """How an error names the values annotation ``tp`` takes (``an integer``, ``one of 'a', 'b'``, ...)."""
    if tp is bool:
        return "true or false"
    if tp is int:
        return "an integer"
    if tp is float:
        return "a number"
    if tp is str:
        return "a string"
    if typing.get_origin(tp) is typing.Literal:
        return "one of " + ", ".join(repr(a) for a in typing.get_args(tp))
    if typing.get_origin(tp) is tuple and typing.get_args(tp)[:1] == (float,):
        return "a list of numbers"
    return "a list of strings"


def matches(value: Any, tp: Any) -> bool:
    """Whether the TOML value ``value`` fits annotation ``tp`` (a bool is not an int; an int is a float; a
    tuple annotation takes a TOML list; ``X | None`` takes what ``X`` takes)."""
    origin = typing.get_origin(tp)
    if origin in (typing.Union, types.UnionType):
        return any(matches(value, a) for a in typing.get_args(tp) if a is not type(None))
    if origin is typing.Literal:
        return value in typing.get_args(tp)
    if origin is tuple:
        item = (typing.get_args(tp) or (str,))[0]
        return isinstance(value, list) and all(matches(v, item) for v in value)
    if tp is bool:
        return isinstance(value, bool)
    if tp is int:
        return isinstance(value, int) and not isinstance(value, bool)
    if tp is float:
        return isinstance(value, int | float) and not isinstance(value, bool)
    if tp is str:
        return isinstance(value, str)
    return True
