"""argparse ``type``s of the bench options: a bad value stops ``sphdem bench`` while it parses.

Each raises :class:`argparse.ArgumentTypeError` naming the bad value and what is allowed;
argparse puts the option in front (``sphdem bench sph: error: argument --sizes: ...``) and the
command line ends with that one message and exit code 2. argparse applies a ``type`` to a
string default too, so ``main()`` of a bench gets the converted values (lists for comma lists).
"""
from __future__ import annotations

import argparse
import math
import typing
from pathlib import Path
from typing import Any, Callable, Iterable


def positive_int(text: str) -> int:
    """An integer > 0."""
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value <= 0:
        raise argparse.ArgumentTypeError(f"{text!r}: not a positive integer")
    return value


def non_negative_int(text: str) -> int:
    """An integer >= 0."""
    try:
        value = int(text)
    except ValueError:
        value = -1
    if value < 0:
        raise argparse.ArgumentTypeError(f"{text!r}: not an integer >= 0")
    return value


def number_in(lo: float = 0.0, hi: float = math.inf, lo_open: bool = True) -> Callable[[str], float]:
    """A type for a finite number in (lo, hi] (``lo_open``) or [lo, hi]."""
    if hi < math.inf:
        name = f"a number in {'(' if lo_open else '['}{lo:g}, {hi:g}]"
    else:
        name = "a positive number" if (lo, lo_open) == (0.0, True) else f"a number {'>' if lo_open else '>='} {lo:g}"

    def number(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            value = math.nan
        if not (math.isfinite(value) and (lo < value if lo_open else lo <= value) and value <= hi):
            raise argparse.ArgumentTypeError(f"{text!r}: not {name}")
        return value

    return number


positive_float = number_in()


def case_file(text: str) -> str:
    """The path of an existing file (its contents are checked when it is loaded)."""
    if not Path(text).is_file():
        raise argparse.ArgumentTypeError(f"{text!r}: no such file")
    return text


def case_choices(section: type, name: str) -> tuple[str, ...]:
    """The values a ``Literal`` key of a case section allows, so that a bench offers the case file's."""
    return typing.get_args(typing.get_type_hints(section)[name])


def comma_list(convert: Callable[[str], Any] = str, choices: Iterable | None = None,
               allow_empty: bool = False) -> Callable[[str], list]:
    """A type for a comma list: each item converted by ``convert`` (int, float, str or one of the
    types above, e.g. ``positive_int``), then checked against ``choices``. Empty items are
    skipped; a list with none is refused unless ``allow_empty``."""
    allowed = tuple(choices) if choices is not None else None

    def one(item: str, text: str):
        where = repr(item) if item == text.strip() else f"{item!r} in {text!r}"
        try:
            value = convert(item)
        except argparse.ArgumentTypeError as e:  # its message starts with the item
            raise argparse.ArgumentTypeError(where + str(e).removeprefix(repr(item))) from None
        except ValueError:
            raise argparse.ArgumentTypeError(f"{where}: not {_KINDS.get(convert, 'valid')}") from None
        if allowed is not None and value not in allowed:
            raise argparse.ArgumentTypeError(f"{where}: not one of {', '.join(map(str, allowed))}")
        return value

    def parse(text: str) -> list:
        items = [item.strip() for item in text.split(",") if item.strip()]
        if not items and not allow_empty:
            raise argparse.ArgumentTypeError(f"{text!r}: an empty list")
        return [one(item, text) for item in items]

    return parse


_KINDS = {int: "an integer", float: "a number"}
