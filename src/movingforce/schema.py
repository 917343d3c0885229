"""Declarative validation of nested tables (TOML documents) that names the full path of a bad key.

A schema is a :class:`Table` of :class:`Key` entries ``(name, type, default, constraint,
required)``. :func:`validate` reads a document against it once and returns plain Python values
(floats, ints, tuples, nested dicts) with the defaults filled in, or raises
:class:`~movingforce.errors.ScenarioError` with one line such as
``scenario: 'vehicles[1].speed' must be positive, got -3.0``.

Types accept what TOML produces and what Python code builds: numpy scalars, numpy arrays and
tuples wherever numbers or lists of numbers are expected. Values are shown in messages as plain
numbers, never as numpy reprs.

An array of tables is a :data:`TABLES` key whose ``table`` is the schema of one element; element
``i`` is reported as ``name[i]``, and tables nest to any depth:

>>> HARMONIC = Table((
...     Key("amplitude", NUMBERS, required=True, constraint=Per("axle_offsets", "axle")),
...     Key("frequency", NUMBER, required=True, constraint=Range(0)),
... ))
>>> VEHICLE = Table((
...     Key("speed", NUMBER, required=True, constraint=POSITIVE),
...     Key("axle_offsets", NUMBERS, (0.0,)),
...     Key("harmonics", TABLES, (), table=HARMONIC),
... ))
>>> TRAFFIC = Table((Key("vehicles", TABLES, required=True, table=VEHICLE),))
>>> validate({"vehicles": [{"speed": 20}]}, TRAFFIC, "demo")
{'vehicles': ({'speed': 20.0, 'axle_offsets': (0.0,), 'harmonics': ()},)}
>>> validate({"vehicles": [{"speed": 20}, {"speed": -3}]}, TRAFFIC, "demo")
Traceback (most recent call last):
...
movingforce.errors.ScenarioError: demo: 'vehicles[1].speed' must be positive, got -3.0
>>> validate({"vehicles": [{"speed": 1, "harmonics": [{"amplitude": 1, "frequency": -2}]}]},
...          TRAFFIC, "demo")
Traceback (most recent call last):
...
movingforce.errors.ScenarioError: demo: 'vehicles[0].harmonics[0].frequency' must be >= 0, got -2.0

Order of the checks in one table: unknown keys, mutually exclusive keys, missing keys, types,
constraints, keys gated by another key's value (``when``), then the nested tables. Constraints
see the values of the enclosing tables, so a length can follow a key of a parent table
(:class:`Per`); rules between sections (a sensor inside the span) are left to the caller.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from .errors import ScenarioError

__all__ = [
    "BOOLEAN", "INTEGER", "LIST", "NUMBER", "NUMBERS", "POSITIVE", "STRING", "STRINGS", "TABLE",
    "TABLES", "TABLE_OR_TABLES", "Key", "OneOf", "Per", "Range", "Rule", "Table", "show",
    "validate",
]

SHOWN_CHARACTERS = 80  # a value longer than this is cut in messages, which stay one line


class Invalid(Exception):
    """A value broke a rule: ``text`` completes "'<path><at>' ...", ``value`` is shown after."""

    def __init__(self, text: str, value: Any, at: str = "") -> None:
        super().__init__(text)
        self.text, self.value, self.at = text, value, at


def show(value: Any) -> str:
    """A value as it would be written in TOML, plain numbers, one line, at most ~80 characters."""
    text = _show(value)
    return text if len(text) <= SHOWN_CHARACTERS else text[: SHOWN_CHARACTERS - 3] + "..."


def _show(value: Any) -> str:
    if isinstance(value, np.ndarray):
        value = value.tolist()
    elif isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_show(v) for v in value) + "]"
    if isinstance(value, Mapping):
        return "{" + ", ".join(f"{_clean(str(k))} = {_show(v)}" for k, v in value.items()) + "}"
    if isinstance(value, float | int):
        return repr(value)
    return _clean(repr(value))


def _clean(text: str) -> str:
    """Escape unprintable characters (newlines in a key name) so a message stays one line."""
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)


# --- types --------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Type:
    """A value type: ``convert`` returns the plain value or raises :class:`Invalid`."""

    name: str
    convert: Callable[[Any], Any]
    nested: bool = False  # a table or an array of tables, read against ``Key.table``

    def __repr__(self) -> str:
        return self.name


def _plain(value: Any) -> Any:
    """numpy arrays and scalars as Python lists and scalars."""
    if isinstance(value, np.ndarray | np.generic):
        return value.tolist()
    return value


def _number(value: Any) -> float:
    if type(value) is float and math.isfinite(value):  # the common case, without the ABCs
        return value
    value = _plain(value)
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise Invalid("must be a number", value)
    try:
        number = float(value)
    except OverflowError:  # a Python int beyond the float range
        number = math.inf
    if not math.isfinite(number):
        raise Invalid("must be a finite number", value)
    return number


def _integer(value: Any) -> int:
    value = _plain(value)
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise Invalid("must be an integer", value)
    return int(value)


def _items(value: Any, text: str) -> list:
    """A list, tuple or 1-d array as a non-empty Python list."""
    value = _plain(value)
    if not isinstance(value, list | tuple) or not value:
        raise Invalid(text, value)
    return list(value)


def _elements(items: list, convert: Callable[[Any], Any]) -> tuple:
    out = []
    for i, item in enumerate(items):
        try:
            out.append(convert(item))
        except Invalid as error:
            raise Invalid(error.text, error.value, f"[{i}]{error.at}") from None
    return tuple(out)


def _numbers(value: Any) -> tuple[float, ...]:
    value = _plain(value)
    if not isinstance(value, list | tuple):
        try:
            return (_number(value),)
        except Invalid:
            raise Invalid("must be a number or a list of numbers", value) from None
    return _elements(_items(value, "must be a number or a non-empty list of numbers"), _number)


def _integers(value: Any) -> tuple[int, ...]:
    return _elements(_items(value, "must be a non-empty list of integers"), _integer)


def _boolean(value: Any) -> bool:
    if not isinstance(value, bool | np.bool_):
        raise Invalid("must be true or false", value)
    return bool(value)


def _string(value: Any) -> str:
    if not isinstance(value, str):
        raise Invalid("must be a string", value)
    return str(value)


def _name(value: Any) -> str:
    if not isinstance(value, str) or not value:
        raise Invalid("must be a non-empty string", value)
    return str(value)


def _strings(value: Any) -> tuple[str, ...]:
    return _elements(_items(value, "must be a non-empty list of strings"), _name)


def _list(value: Any) -> list:
    return _items(value, "must be a non-empty list of values")


def _table(value: Any) -> Mapping:
    if not isinstance(value, Mapping):
        raise Invalid("must be a table", value)
    return value


def _tables(value: Any) -> tuple[Mapping, ...]:
    if not isinstance(value, list | tuple):
        raise Invalid("must be an array of tables", value)
    return _elements(list(value), _table)


NUMBER = Type("number", _number)
"""A finite real number (int, float, numpy scalar; not a boolean), returned as float."""
INTEGER = Type("integer", _integer)
"""An integer (int or numpy integer; not a boolean or a float), returned as int."""
NUMBERS = Type("numbers", _numbers)
"""A number or a non-empty list / tuple / 1-d array of numbers, returned as a tuple of floats."""
INTEGERS = Type("integers", _integers)
"""A non-empty list of integers."""
BOOLEAN = Type("boolean", _boolean)
"""true or false (bool or numpy bool)."""
STRING = Type("string", _string)
"""A string."""
STRINGS = Type("strings", _strings)
"""A non-empty list of non-empty strings, returned as a tuple."""
LIST = Type("list", _list)
"""A non-empty list of values of any type, returned as a list."""
TABLE = Type("table", _table, nested=True)
"""A table: read against ``Key.table``, or returned as a dict when the key has no table."""
TABLES = Type("array of tables", _tables, nested=True)
"""An array of tables, each read against ``Key.table``, returned as a tuple of dicts."""


def _table_or_tables(value: Any):
    if isinstance(value, Mapping):
        return value
    if not isinstance(value, list | tuple):
        raise Invalid("must be a table or an array of tables", value)
    return _tables(value)


TABLE_OR_TABLES = Type("table or array of tables", _table_or_tables, nested=True)
"""One table (``[x]``) or an array of them (``[[x]]``), each read against ``Key.table``: a
dict for one table, a tuple of dicts for an array (elements reported as ``x[i].key``)."""


# --- constraints --------------------------------------------------------------------------------

Scope = tuple[Mapping, ...]  # validated values of this table, then of each enclosing one


def _each(value: Any, test: Callable[[Any], bool], text: str) -> None:
    """Apply ``test`` to a value, or to every item of a list (naming the item if several)."""
    items = value if isinstance(value, tuple | list) else (value,)
    for i, item in enumerate(items):
        if not test(item):
            raise Invalid(text, item, f"[{i}]" if len(items) > 1 else "")


@dataclass(frozen=True)
class Range:
    """low <= x <= high (open ends with ``low_open`` / ``high_open``), on a number or each item.

    ``note`` explains a limit in the message, e.g. "the modal model's practical range".
    """

    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False
    note: str = ""

    def text(self) -> str:
        if self.low == 0 and self.low_open and self.high is None:
            text = "must be positive"
        elif self.high is None:
            text = f"must be {'>' if self.low_open else '>='} {show(self.low)}"
        elif self.low is None:
            text = f"must be {'<' if self.high_open else '<='} {show(self.high)}"
        else:
            text = (f"must be in {'(' if self.low_open else '['}{show(self.low)}, "
                    f"{show(self.high)}{')' if self.high_open else ']'}")
        return f"{text} ({self.note})" if self.note else text

    def check(self, value: Any, scope: Scope) -> None:
        def inside(x):
            above = self.low is None or (x > self.low if self.low_open else x >= self.low)
            below = self.high is None or (x < self.high if self.high_open else x <= self.high)
            return above and below

        _each(value, inside, self.text())


POSITIVE = Range(0, low_open=True)
"""x > 0."""


@dataclass(frozen=True)
class OneOf:
    """The string (or each string of a list) is one of ``choices``; ``text`` overrides the
    default "must be one of a, b, c"."""

    choices: Sequence[str]
    text: str | None = None

    def check(self, value: Any, scope: Scope) -> None:
        _each(value, lambda x: x in self.choices,
              self.text or f"must be one of {', '.join(map(str, self.choices))}")


@dataclass(frozen=True)
class Rule:
    """Any predicate on the whole value, or on item ``index`` of it, with its message text."""

    test: Callable[[Any], bool]
    text: str
    index: int | None = None

    def check(self, value: Any, scope: Scope) -> None:
        if self.index is None:
            if not self.test(value):
                raise Invalid(self.text, value)
        elif len(value) > self.index and not self.test(value[self.index]):
            raise Invalid(self.text, value[self.index], f"[{self.index}]")


@dataclass(frozen=True)
class Per:
    """One value per item of the list ``key`` of this table or an enclosing one (one value per
    axle, per gauge); with ``single`` one value is also accepted and applies to every item."""

    key: str
    noun: str
    single: bool = True

    def check(self, value: Any, scope: Scope) -> None:
        others = next((t[self.key] for t in scope if t.get(self.key) is not None), None)
        if others is None:  # the key is absent: its own entry reports that
            return
        count = len(others)
        if len(value) == count or (self.single and len(value) == 1):
            return
        text = f"one per {self.noun} ({count})"
        raise Invalid(f"must be one value or {text}" if self.single else f"must have {text}",
                      value)


# --- schema -------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Key:
    """One entry of a table.

    Parameters
    ----------
    name : str
        The key as written in the document.
    type : Type
        NUMBER, INTEGER, NUMBERS, BOOLEAN, STRING, STRINGS, LIST, TABLE or TABLES.
    default : optional
        Value when the key is absent (already in the converted form; a nested table's default
        is read against its table, so ``{}`` fills in the defaults of its keys).
    constraint : Range, OneOf, Rule, Per or a tuple of them
        Checked in order on the converted value (not on an absent key's default).
    required : bool
        The key must be given (if ``when`` is set: only when its condition holds).
    table : Table, optional
        Schema of a TABLE or of each element of a TABLES key.
    when : (str, tuple of values), optional
        The key belongs to the table only when the sibling key has one of these values, e.g.
        ``("model", ("rigid",))``.
    """

    name: str
    type: Type
    default: Any = None
    constraint: Any = ()
    required: bool = False
    table: Table | None = None
    when: tuple[str, tuple] | None = None

    @property
    def constraints(self) -> tuple:
        return self.constraint if isinstance(self.constraint, tuple) else (self.constraint,)


@dataclass(frozen=True)
class Table:
    """The schema of a table.

    Parameters
    ----------
    keys : tuple of Key
    exclusive : tuple of tuples of key names
        Groups of which at most one key may be given.
    one_of : tuple of tuples of key names
        Groups of which exactly one key must be given.
    other : Key, optional
        Entry for any key not in ``keys`` (free-form tables); without it such keys are unknown.
    noun : str
        What a key of this table is called in "unknown <noun>" messages.
    """

    keys: tuple[Key, ...]
    exclusive: tuple[tuple[str, ...], ...] = ()
    one_of: tuple[tuple[str, ...], ...] = ()
    other: Key | None = None
    noun: str = "key"

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(k.name for k in self.keys)

    def key(self, name: str) -> Key | None:
        return next((k for k in self.keys if k.name == name), self.other)


# --- one value: the same rules for a method's options and the CLI's arguments -----------------

def message(error: Invalid) -> str:
    """The rule a value broke and the value, e.g. ``must be positive, got -3.0``."""
    return f"{error.text}, got {show(error.value)}"


def checked(value: Any, kind: Type, constraints: Sequence = ()) -> Any:
    """``value`` converted by ``kind`` and checked against ``constraints`` (those that look at
    the value alone: :class:`Range`, :class:`OneOf`, :class:`Rule`); :class:`Invalid` if not."""
    value = kind.convert(value)
    for constraint in constraints:
        constraint.check(value, ())
    return value


def _from_text(text: str, kind: Type) -> Any:
    """A command-line word as the value a TOML file would give for ``kind``."""
    try:
        if kind is INTEGER:
            return int(text)
        if kind is NUMBER:
            return float(text)
        if kind is NUMBERS:
            return [float(word) for word in text.split(",") if word.strip()]
        if kind is INTEGERS:
            return [int(word) for word in text.split(",") if word.strip()]
        if kind is STRINGS:
            return [word.strip() for word in text.split(",") if word.strip()]
    except ValueError:
        raise Invalid({INTEGER: "must be a whole number", NUMBER: "must be a number",
                       INTEGERS: "must be comma-separated whole numbers"}.get(
            kind, "must be comma-separated numbers"), text) from None
    return text


def argument_type(kind: Type, *constraints, unit: str = "") -> Callable[[str], Any]:
    """An argparse ``type=``: the word read as ``kind`` (lists comma-separated) and checked
    against ``constraints``, with the schema's message (``unit`` after a number's limit)."""
    import argparse

    def parse(text: str) -> Any:
        try:
            return checked(_from_text(text, kind), kind, constraints)
        except Invalid as error:
            words = error.text + (unit if any(c.isdigit() for c in error.text[-3:]) else "")
            got = f"{show(error.value)} in {text}" if error.at else text
            raise argparse.ArgumentTypeError(f"{words}, got {got}") from None

    parse.__name__ = {INTEGER: "whole number", NUMBER: "number"}.get(kind, kind.name)
    return parse


def _join(path: str, name: Any) -> str:
    return f"{path}.{name}" if path else str(name)


def _fail(label: str, path: str, error: Invalid) -> ScenarioError:
    return ScenarioError(
        f"{label}: '{_clean(path + error.at)}' {error.text}, got {show(error.value)}"
    )


def _called(table: Table, path: str, name: str) -> str:
    """A key as a reader would write it: [table], [[array]] or 'key'."""
    key = table.key(name)
    full = _clean(_join(path, name))
    if key is not None and key.type is TABLE:
        return f"[{full}]"
    if key is not None and key.type is TABLES:
        return f"[[{full}]]"
    return f"'{full}'"


def validate(data: Any, table: Table, label: str, path: str = "", scope: Scope = ()) -> dict:
    """Check ``data`` against ``table`` and return its values with the defaults filled in.

    Parameters
    ----------
    data : mapping
        The document (or one of its tables), as read from TOML or built in Python.
    table : Table
        Its schema.
    label : str
        Prefix of the messages ("scenario", "study").
    path : str
        Path of ``data`` in the document ("" at the top, "vehicles[1]" below).
    scope : tuple of dicts
        Validated values of the enclosing tables, innermost first (for :class:`Per`).

    Returns
    -------
    dict
        Every key of the table (absent ones at their default) plus any ``other`` keys given.

    Raises
    ------
    ScenarioError
        One line naming the full path of the first bad key.
    """
    if not isinstance(data, Mapping):
        where = f"'{path}'" if path else "the document"
        raise ScenarioError(f"{label}: {where} must be a table, got {show(data)}")
    given = set(data)
    if table.other is None:
        unknown = sorted(given - set(table.names), key=str)
        if unknown:
            raise ScenarioError(
                f"{label}: unknown {table.noun} '{_clean(_join(path, unknown[0]))}' "
                f"(allowed: {', '.join(sorted(table.names))})"
            )
    for group in table.exclusive:
        present = [n for n in group if n in given]
        if len(present) > 1:
            names = " or ".join(_called(table, path, n) for n in present)
            raise ScenarioError(f"{label}: give {names}, not both")
    for group in table.one_of:
        if sum(n in given for n in group) != 1:
            names = " or ".join(_called(table, path, n) for n in group)
            raise ScenarioError(f"{label}: give exactly one of {names}")
    for key in table.keys:
        if key.required and key.when is None and key.name not in given:
            raise ScenarioError(f"{label}: missing key '{_join(path, key.name)}'")

    extra = sorted(given - set(table.names), key=str)
    entries = [*table.keys, *(replace(table.other, name=n) for n in extra)]
    out: dict = {}
    chain = (out, *scope)
    # all types first, then the constraints and gates, which may read any sibling's value
    for key in entries:
        if not key.type.nested:
            out[key.name] = _converted(label, path, key, data)
    for key in entries:
        if not key.type.nested and key.name in given:
            _constrain(label, path, key, out[key.name], chain)
    for key in entries:
        _gate(label, path, key, given, out)
    for key in entries:
        if key.type.nested:
            out[key.name] = _nested(label, path, key, data, chain)
    return out


def _converted(label: str, path: str, key: Key, data: Mapping) -> Any:
    if key.name not in data:
        return key.default
    try:
        return key.type.convert(data[key.name])
    except Invalid as error:
        raise _fail(label, _join(path, key.name), error) from None


def _constrain(label: str, path: str, key: Key, value: Any, scope: Scope) -> None:
    for constraint in key.constraints:
        try:
            constraint.check(value, scope)
        except Invalid as error:
            raise _fail(label, _join(path, key.name), error) from None


def _nested(label: str, path: str, key: Key, data: Mapping, scope: Scope) -> Any:
    """A TABLE or TABLES key, read against its own table."""
    if key.name not in data and key.default is None:
        return None
    if key.name in data:
        value = _converted(label, path, key, data)
        _constrain(label, path, key, value, scope)
    else:
        value = key.type.convert(key.default)
    where = _join(path, key.name)
    if key.type is TABLE or (key.type is TABLE_OR_TABLES and isinstance(value, Mapping)):
        return dict(value) if key.table is None else validate(value, key.table, label, where,
                                                               scope)
    return tuple(dict(v) if key.table is None else
                 validate(v, key.table, label, f"{where}[{i}]", scope)
                 for i, v in enumerate(value))


def _gate(label: str, path: str, key: Key, given: set, out: dict) -> None:
    """A key that belongs to the table only for some values of a sibling key."""
    if key.when is None:
        return
    name, (sibling, allowed) = key.name, key.when
    allowed = allowed if isinstance(allowed, tuple) else (allowed,)
    values = " or ".join(f'"{v}"' for v in allowed)
    if name in given and out.get(sibling) not in allowed:
        if out.get(sibling) is None:
            raise ScenarioError(
                f"{label}: '{_join(path, name)}' needs '{_join(path, sibling)}' = {values}"
            )
        raise ScenarioError(f"{label}: '{_join(path, name)}' is for {sibling} = {values}")
    if key.required and name not in given and out.get(sibling) in allowed:
        raise ScenarioError(
            f"{label}: missing key '{_join(path, name)}' ({sibling} = \"{out[sibling]}\")"
        )
