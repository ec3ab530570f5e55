"""Typed case-file sections.

A section is a frozen dataclass whose fields are declared with :func:`key`, which carries
the documentation, unit and value check of the key. :func:`parse` turns a TOML table into
that dataclass and reports the first problem as a :class:`~sphdem.errors.CaseError` that
names the key path (``walls[2].min``) and the reason. The case-file reference in
``docs/case-file.md`` is generated from the same declarations (``python -m sphdem.casedoc``),
so documentation and parser cannot drift apart.

Supported annotations: ``float``, ``int``, ``bool``, ``str``, ``Vec3``, ``list[float]``,
``list[list[float]]``, ``Literal[...]`` (a model family chosen by name), ``X | None``,
a nested section and ``list[Section]`` (an array of tables). Two declarations read from a
registry that other packages extend, asked when a file is read or documented: a ``str`` key
with ``choices`` (a name such as ``[dem].engine``, checked and documented like a
``Literal``) and :func:`sections` (a group of sub-sections named by the registry, such as
each DEM engine's own ``[dem.<engine>]``).
"""
from __future__ import annotations

import dataclasses
import json
import math
import types
import typing
from pathlib import Path
from typing import Any, Callable, Iterable, Literal, get_args, get_origin

from .errors import CaseError

Vec3 = tuple[float, float, float]

Check = Callable[[Any], "str | None"]


def key(default: Any = dataclasses.MISSING, *, doc: str, unit: str = "", check: Check | None = None,
        path: bool = False, choices: Callable[[], Iterable[str]] | None = None):
    """Declare one case-file key: its default (omit for a required key), doc, SI unit and check;
    ``path``: a file name relative to the case file; ``choices``: the names a ``str`` key may take,
    asked of a registry when the file is read (so packages can add names)."""
    meta = {"doc": doc, "unit": unit, "check": check, "path": path, "choices": choices}
    if isinstance(default, (list, dict)):
        value = default
        return dataclasses.field(default_factory=lambda: type(value)(value), metadata=meta)
    return dataclasses.field(default=default, metadata=meta)


def sections(classes: Callable[[], dict[str, type]]):
    """Declare a group of optional sub-sections whose names and classes ``classes()`` gives, a registry
    other packages extend (each DEM engine's options). Each is the sub-table of its name, a key of the
    enclosing table (``[dem.warp_dem]``); absent ones take their defaults. The field holds all of them,
    a dict name -> section. A class's ``summary`` (else its docstring's first line) is its row's
    meaning in the reference."""
    return dataclasses.field(default_factory=lambda: {name: cls() for name, cls in classes().items()},
                             metadata={"sections": classes})


def internal(default: Any = None):
    """A field filled by the program (e.g. the case file's path), not read from the file."""
    return dataclasses.field(default=default, metadata={"internal": True}, compare=False)


# ---- value checks: each returns None when fine, else the reason -----------------------------

def positive(v):
    return None if v > 0 else f"must be > 0 (got {v})"


def non_negative(v):
    return None if v >= 0 else f"must be >= 0 (got {v})"


def in_range(lo: float, hi: float, *, lo_open: bool = False, hi_open: bool = False) -> Check:
    def check(v):
        ok_lo = v > lo if lo_open else v >= lo
        ok_hi = v < hi if hi_open else v <= hi
        if ok_lo and ok_hi:
            return None
        lb = "(" if lo_open else "["
        rb = ")" if hi_open else "]"
        return f"must lie in {lb}{lo}, {hi}{rb} (got {v})"
    return check


def each(check: Check) -> Check:
    def check_all(values):
        for v in values:
            reason = check(v)
            if reason:
                return reason
        return None
    return check_all


def nonzero_vector(v):
    return None if any(c != 0 for c in v) else "must not be the zero vector"


# ---- parsing ---------------------------------------------------------------------------------

def _toml(v) -> str:
    """A value as TOML that reads back to it exactly (floats by repr; a JSON string is a TOML string)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml(x) for x in v) + "]"
    return repr(v) if isinstance(v, float) else str(v)


def _one_of(choices) -> str:
    return "one of " + ", ".join(repr(c) for c in choices)


def _unknown_choice(path: str, value, choices) -> CaseError:
    return CaseError(path, f"unknown choice {value!r}; choose " + _one_of(choices))


def _type_name(tp) -> str:
    if tp == Vec3:
        return "[x, y, z] of numbers"
    origin = get_origin(tp)
    if origin is Literal:
        return _one_of(get_args(tp))
    if origin in (typing.Union, types.UnionType):
        inner = [a for a in get_args(tp) if a is not type(None)]
        return _type_name(inner[0])
    if origin is list:
        (inner,) = get_args(tp)
        if dataclasses.is_dataclass(inner):
            return f"array of [[{inner.__name__}]] tables"
        return f"list of {_type_name(inner)}"
    if dataclasses.is_dataclass(tp):
        return "table"
    return {float: "number", int: "integer", bool: "true/false", str: "string"}.get(tp, str(tp))


def _convert(tp, value, path: str):
    """Convert one TOML value to the annotated type, or raise CaseError naming ``path``."""
    origin = get_origin(tp)
    if origin in (typing.Union, types.UnionType):
        inner = [a for a in get_args(tp) if a is not type(None)]
        if value is None:
            return None
        return _convert(inner[0], value, path)
    if origin is Literal:
        choices = get_args(tp)
        if value not in choices:
            raise _unknown_choice(path, value, choices)
        return value
    if tp == Vec3:
        if not isinstance(value, list) or len(value) != 3 or not all(_is_number(c) for c in value):
            raise CaseError(path, f"expected [x, y, z] of three numbers (got {value!r})")
        out = tuple(float(c) for c in value)
        if not all(math.isfinite(c) for c in out):
            raise CaseError(path, f"must be finite (got {value!r})")
        return out
    if origin is list:
        (inner,) = get_args(tp)
        if not isinstance(value, list):
            raise CaseError(path, f"expected {_type_name(tp)} (got {type(value).__name__} {value!r})")
        return [_convert(inner, v, f"{path}[{i}]") for i, v in enumerate(value)]
    if dataclasses.is_dataclass(tp):
        if not isinstance(value, dict):
            raise CaseError(path, f"expected a table (got {type(value).__name__} {value!r})")
        return parse(tp, value, path)
    if tp is float:
        if not _is_number(value):
            raise CaseError(path, f"expected a number (got {type(value).__name__} {value!r})")
        if not math.isfinite(value):
            raise CaseError(path, f"must be finite (got {value!r})")
        return float(value)
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise CaseError(path, f"expected an integer (got {type(value).__name__} {value!r})")
        return value
    if tp is bool:
        if not isinstance(value, bool):
            raise CaseError(path, f"expected true or false (got {value!r})")
        return value
    if tp is str:
        if not isinstance(value, str):
            raise CaseError(path, f"expected a string (got {type(value).__name__} {value!r})")
        return value
    raise TypeError(f"schema: unsupported annotation {tp!r} at {path}")


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def parse(cls, table: dict, path: str = ""):
    """Parse a TOML table into the section dataclass ``cls``.

    Unknown keys, missing required keys, wrong types and failed checks raise
    :class:`CaseError` with the full key path. After construction the section's own
    ``validate(path)`` method, if it has one, checks relations between keys.
    """
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if not f.metadata.get("internal")}
    groups = {name: f.metadata["sections"]() for name, f in fields.items() if f.metadata.get("sections")}
    prefix = f"{path}." if path else ""
    known = [k for name in fields for k in (groups[name] if name in groups else [name])]
    for name in table:
        if name not in known:
            raise CaseError(f"{prefix}{name}", f"unknown key (known keys here: {', '.join(known)})")
    values = {}
    for name, f in fields.items():
        kpath = f"{prefix}{name}"
        if name in groups:
            values[name] = {s: _convert(sc, table[s], f"{prefix}{s}") if s in table else sc()
                            for s, sc in groups[name].items()}
        elif name in table:
            values[name] = _read(f, hints[name], table[name], kpath)
        elif f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
            raise CaseError(kpath, f"required key missing ({f.metadata.get('doc', '')})")
    obj = cls(**values)
    validate = getattr(obj, "validate", None)
    if validate is not None:
        validate(path)
    return obj


def _read(f: dataclasses.Field, tp, value, path: str):
    """The value of one key as written in the file, converted to ``tp`` and checked."""
    choices = f.metadata.get("choices")
    if choices is not None and value not in tuple(choices()):
        raise _unknown_choice(path, value, choices())
    v = _convert(tp, value, path)
    check = f.metadata.get("check")
    if check is not None and v is not None:
        reason = check(v)
        if reason:
            raise CaseError(path, reason)
    return v


# ---- writing ---------------------------------------------------------------------------------

def dumps(obj, base_dir=None) -> str:
    """The TOML text that :func:`parse` reads back into ``obj`` (a section dataclass).

    Every key is written, defaults too, so the text records everything the run used; absent
    optional sections (None) are left out. Floats are written exactly (repr). With ``base_dir``,
    relative file names (keys declared with ``path=True``) are written as absolute paths, so the
    text can be read from any folder."""
    lines: list[str] = []
    _dump_table(obj, "", lines, base_dir)
    return "\n".join(lines).lstrip("\n") + "\n"


def _dump_table(obj, path: str, lines: list[str], base_dir) -> None:
    tables = []
    for f in dataclasses.fields(obj):
        v = getattr(obj, f.name)
        if f.metadata.get("internal") or v is None:
            continue
        sub = f"{path}.{f.name}" if path else f.name
        if f.metadata.get("sections"):
            tables += [(f"{path}.{name}" if path else name, item, False) for name, item in v.items()]
        elif dataclasses.is_dataclass(v):
            tables.append((sub, v, False))
        elif isinstance(v, list) and v and dataclasses.is_dataclass(v[0]):
            tables += [(sub, item, True) for item in v]
        else:
            if f.metadata.get("path") and v and base_dir is not None and not Path(v).is_absolute():
                v = str((Path(base_dir) / v).resolve())
            lines.append(f"{f.name} = {_toml(v)}")
    for sub, item, array in tables:
        lines += ["", f"[[{sub}]]" if array else f"[{sub}]"]
        _dump_table(item, sub, lines, base_dir)


# ---- documentation ---------------------------------------------------------------------------

def describe(cls, heading: str, level: int = 2, seen: set | None = None) -> list[str]:
    """Markdown reference of a section and the sections nested in it."""
    seen = set() if seen is None else seen
    hints = typing.get_type_hints(cls)
    lines = [f"{'#' * level} `{heading}`", ""]
    if cls.__doc__:
        lines += [_first_paragraph(cls), ""]
    lines += ["| key | type | unit | default | meaning |", "|---|---|---|---|---|"]
    nested = []
    for f in dataclasses.fields(cls):
        if f.metadata.get("internal"):
            continue
        if f.metadata.get("sections"):
            for name, section in f.metadata["sections"]().items():
                lines.append(f"| `{name}` | {_type_name(section)} |  |  | "
                             f"{getattr(section, 'summary', '') or _first_paragraph(section)} |")
                if section not in seen:
                    seen.add(section)
                    nested.append((section, f"{heading}.{name}"))
            continue
        tp = hints[f.name]
        lines.append(_row(f, tp))
        inner = get_args(tp)[0] if get_origin(tp) is list else tp
        if get_origin(inner) in (typing.Union, types.UnionType):
            inner = [a for a in get_args(inner) if a is not type(None)][0]
        if dataclasses.is_dataclass(inner) and inner not in seen:
            seen.add(inner)
            sub = f"{heading}.{f.name}" + ("[]" if get_origin(tp) is list else "")
            nested.append((inner, sub))
    lines.append("")
    for inner, sub in nested:
        lines += describe(inner, sub, level + 1, seen)
    return lines


def _first_paragraph(cls) -> str:
    return typing.cast(str, cls.__doc__).strip().split("\n\n")[0].replace("\n", " ")


def _row(f: dataclasses.Field, tp) -> str:
    """The reference's table row of one key."""
    if f.default is not dataclasses.MISSING:
        default = "" if f.default is None or dataclasses.is_dataclass(f.default) else _toml(f.default)
    elif f.default_factory is not dataclasses.MISSING:
        default = _toml(f.default_factory())
    else:
        default = "**required**"
    choices = f.metadata.get("choices")
    kind = _one_of(choices()) if choices is not None else _type_name(tp)
    return f"| `{f.name}` | {kind} | {f.metadata.get('unit', '')} | {default} | {f.metadata.get('doc', '')} |"
