"""What a decoded value must be to fill a message's field: the checks :func:`shared.messages.decode` runs.

Each field type gets its checker once (:func:`checker`, cached), so decoding walks no type hints: resolving
them took a quarter of an in-process mission's time. A float must be a finite number (NaN only where the
message allows it), an int an integer within 2**62, a str at most 4096 characters, a list at most
:data:`MAX_LIST_LEN` items. A list of finite floats (a scan's ranges) is checked in one pass. A value that
does not fit raises :class:`Misfit` with what is wrong; the path to it (``.boxes``, ``[2]``, ``.score``) is
added on the way out, so that a message that fits builds no path strings.

>>> from dataclasses import dataclass, field
>>> @dataclass
... class Ranges:
...     nan_ok = frozenset()
...     ranges: list[float] = field(default_factory=list)
...     def validate(self):
...         pass
>>> message_checker(Ranges)({"ranges": [1.0, 2]})
Ranges(ranges=[1.0, 2.0])
>>> try:
...     message_checker(Ranges)({"ranges": [1.0, "2"]})
... except Misfit as misfit:
...     print("".join(reversed(misfit.path)), misfit.text)
.ranges[1] expected a number, got str
"""

from __future__ import annotations

import dataclasses
import functools
import math
import typing
from collections.abc import Callable
from typing import Any, TypeVar

#: Longest list in any message (trace points, detections, landmarks...).
MAX_LIST_LEN = 100_000

T = TypeVar("T")


class Misfit(Exception):
    """A decoded value that does not fit its field's type: what is wrong, and the path to it (``.boxes``, ``[2]``,
    ``.score``, innermost first), added on the way out so that a message that fits builds no path strings."""

    def __init__(self, text: str) -> None:
        super().__init__(text)
        self.text = text
        self.path: list[str] = []


Checker = Callable[[Any], Any]
_FLOAT_ONLY = frozenset({float})


def _float_checker(nan_ok: bool) -> Checker:
    def check(value: Any) -> float:
        if type(value) is float and value - value == 0.0:  # the common case: a finite float (inf - inf is NaN)
            return value
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise Misfit(f"expected a number, got {type(value).__name__}")
        value = float(value)
        if not math.isfinite(value) and not (nan_ok and math.isnan(value)):
            raise Misfit("not finite")
        return value

    return check


def _int(value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise Misfit(f"expected an integer, got {type(value).__name__}")
    if abs(value) > 2**62:
        raise Misfit("integer out of range")
    return value


def _bool(value: Any) -> bool:
    if not isinstance(value, bool):
        raise Misfit("expected a bool")
    return value


def _str(value: Any) -> str:
    if not isinstance(value, str) or len(value) > 4096:
        raise Misfit("expected a string")
    return value


def _bytes(value: Any) -> bytes:
    if not isinstance(value, bytes):
        raise Misfit("expected bytes")
    return value


def _list_checker(item: Checker, floats: bool) -> Checker:
    def check(value: Any) -> list:
        if not isinstance(value, list) or len(value) > MAX_LIST_LEN:
            raise Misfit("expected a list")
        # a list of finite floats (a scan's ranges) in one pass: a NaN or an infinity anywhere makes the sum
        # non-finite (as does an overflow, rare, which the item-by-item path below then lets through)
        if floats and _FLOAT_ONLY.issuperset(map(type, value)) and math.isfinite(sum(value)):
            return value
        try:
            return [item(v) for v in value]
        except Misfit:
            for i, v in enumerate(value):  # only on the way out: which item
                try:
                    item(v)
                except Misfit as misfit:
                    misfit.path.append(f"[{i}]")
                    raise
            raise  # pragma: no cover - an item that misfits once misfits again

    return check


def _dict_checker(key: Checker, val: Checker) -> Checker:
    def check(value: Any) -> dict:
        if not isinstance(value, dict) or len(value) > 1000:
            raise Misfit("expected a map")
        out = {}
        for k, v in value.items():
            k = key(k)
            try:
                out[k] = val(v)
            except Misfit as misfit:
                misfit.path.append(f".{k}")
                raise
        return out

    return check


@functools.cache
def checker(hint: Any, nan_ok: bool) -> Checker:
    """The function that checks and converts a decoded value for a field of type ``hint``: built once per type,
    so decoding walks no type hints (resolving them took a quarter of an in-process mission's time)."""
    origin = typing.get_origin(hint)
    if hint is float:
        return _float_checker(nan_ok)
    simple = {int: _int, bool: _bool, str: _str, bytes: _bytes}.get(hint)
    if simple is not None:
        return simple
    if origin is list:
        (item_hint,) = typing.get_args(hint)
        return _list_checker(checker(item_hint, nan_ok), floats=item_hint is float and not nan_ok)
    if origin is dict:
        key_hint, val_hint = typing.get_args(hint)
        return _dict_checker(checker(key_hint, False), checker(val_hint, nan_ok))
    if isinstance(hint, type) and dataclasses.is_dataclass(hint):  # a nested message
        return message_checker(hint)

    def unsupported(value: Any) -> Any:  # pragma: no cover - not used by current types
        raise Misfit(f"unsupported field type {hint}")

    return unsupported


@functools.cache
def message_checker(cls: type[T]) -> Callable[[Any], T]:
    """The checker of a whole message class (a dataclass with ``nan_ok`` and ``validate()``): a dict of plain values
    in, the validated message out; every field present, each through its :func:`checker`."""
    hints = typing.get_type_hints(cls)
    fields = [(f.name, checker(hints[f.name], f.name in cls.nan_ok)) for f in dataclasses.fields(cls)]

    def check(body: Any) -> T:
        if not isinstance(body, dict):
            raise Misfit("expected a map")
        kwargs = {}
        for name, field_checker in fields:
            if name not in body:
                raise Misfit(f"missing field {name!r}")
            try:
                kwargs[name] = field_checker(body[name])
            except Misfit as misfit:
                misfit.path.append(f".{name}")
                raise
        msg = cls(**kwargs)
        msg.validate()
        return msg

    return check
