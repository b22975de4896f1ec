"""Scenarios as Python objects: a mutable model of the scenario TOML format, built from the loader's own schema.

The keys, tables and arrays of tables of :class:`ScenarioSpec`, :class:`Robot` and :class:`Obstacle` are those
of ``copulacov._core.scenario_schema()`` (docs/scenario_format.md), read when this module is imported, so the
model takes exactly the keys the loader takes. A spec holds only what was set: a key left unset stays unset,
so the loader's defaults and ``[robot_defaults]`` / ``[obstacle_defaults]`` apply to it as they do in a TOML
file. Reading an unset key gives None (:meth:`ScenarioSpec.entry_value` gives the value a robot or obstacle
resolves to). Values are checked by the loader itself when the spec is built (:meth:`ScenarioSpec.build`,
:meth:`ScenarioSpec.validate`), with its messages; a key the format does not have is refused at once, with
the nearest names it does have.

Example::

    spec = ScenarioSpec.from_toml("scenarios/paper_simulation.toml")
    spec.controller.heading_error = "half_turn"
    spec.robots.append(Robot(name="robot4", position_m=(1.0, 2.0), heading_rad=0.3))
    del spec.robots[0]
    result = copulacov.simulate(spec, t_max=50)
"""

from __future__ import annotations

import difflib
import os
import re
from collections.abc import Iterable, Mapping, Sequence
from typing import Any, ClassVar, SupportsIndex, TypeVar, overload

import numpy as np
import tomli_w

from copulacov._core import Scenario, ScenarioError, ScenarioKey, parse_scenario, scenario_schema
from copulacov.scenario import toml_module

__all__ = ["Obstacle", "Robot", "ScenarioSpec", "Table", "UnknownKeyError", "schema_default"]


class UnknownKeyError(ScenarioError, AttributeError):
    """A key the scenario format does not have (a ``ScenarioError`` and an ``AttributeError``): the message
    names it, the nearest keys the table does have, and every key it takes."""


# ----------------------------------------------------------------------------------------------------------
# The schema, grouped by the table each key belongs to

_SCHEMA: list[ScenarioKey] = scenario_schema()
_TABLE_KINDS = ("table", "array of tables")
_TOP = "the top level"


def _group_keys() -> dict[str, dict[str, ScenarioKey]]:
    """Every table's keys by name: ``""`` for the top level, ``"simulation"``, ``"robots"`` (``robots[].x``),
    and each table of defaults (``robot_defaults``) with the keys that name it as their ``defaults_path``."""
    groups: dict[str, dict[str, ScenarioKey]] = {"": {}}
    for key in _SCHEMA:
        if key.kind in _TABLE_KINDS:
            groups[""][key.path] = key
            groups.setdefault(key.path, {})
            continue
        table, _, name = key.path.rpartition(".")
        groups.setdefault(table.removesuffix("[]"), {})[name] = key
        if key.defaults_path:
            defaults_table, _, defaults_name = key.defaults_path.rpartition(".")
            groups.setdefault(defaults_table, {})[defaults_name] = key
    return groups


_GROUPS = _group_keys()
_TOP_KEYS = _GROUPS[""]
_TABLES = [name for name, key in _TOP_KEYS.items() if key.kind == "table"]
_ARRAYS = [name for name, key in _TOP_KEYS.items() if key.kind == "array of tables"]
_TOP_VALUES = [name for name, key in _TOP_KEYS.items() if key.kind not in _TABLE_KINDS]


def _table_label(table: str) -> str:
    return f"[{table}]" if table else _TOP


def _unknown(source: str, where: str, name: str, table: str) -> UnknownKeyError:
    known = list(_GROUPS[table])
    # The closest names, and others only as close as they are (no long list of distant guesses).
    scores = sorted(((difflib.SequenceMatcher(None, name, k).ratio(), k) for k in known), reverse=True)
    near = [k for score, k in scores[:3] if score >= 0.5 and score >= scores[0][0] - 0.1] if scores else []
    hint = f" did you mean {' or '.join(near)}?" if near else ""
    prefix = f"{source}: " if source else ""
    return UnknownKeyError(f"{prefix}{where}{name}: unknown key;{hint} {_table_label(table)} takes: {', '.join(known)}")


def schema_default(path: str) -> Any:
    """The loader's default of the key at ``path`` (``"simulation.dt_s"``, ``"robots[].delta"``) as a Python
    value, or None when it has none of its own (a required key, or one whose default follows from other keys:
    ``ScenarioKey.default_note``). Raises :class:`UnknownKeyError` for a path the schema does not list."""
    for key in _SCHEMA:
        if key.path == path:
            return toml_module().loads("v = " + key.default_value)["v"] if key.default_value else None
    raise UnknownKeyError(f"{path}: not a key of the scenario format (docs/scenario_format.md)")


# ----------------------------------------------------------------------------------------------------------
# Values: what TOML can hold, NumPy's included


def _plain(value: Any, where: str) -> Any:
    """``value`` as plain Python for TOML: NumPy scalars and arrays become numbers, booleans and lists."""
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value)
    if isinstance(value, str):
        return value
    if isinstance(value, np.ndarray):
        return _plain(value.tolist(), where)
    if isinstance(value, (list, tuple)):
        return [_plain(v, where) for v in value]
    raise ScenarioError(
        f"{where} = {value!r}: a {type(value).__name__} is not a scenario value "
        "(numbers, booleans, strings, and lists or NumPy arrays of them)"
    )


def _rst(text: str) -> str:
    """Schema text for a reStructuredText docstring: the characters that mark up are escaped."""
    return re.sub(r"([\\*`|_])", r"\\\1", text)


def _key_docs(keys: Mapping[str, ScenarioKey], indent: str = "", defaults_table: bool = False) -> str:
    lines = []
    for name, key in keys.items():
        facts = [key.kind]
        if key.required and not defaults_table:  # an entry needs it from itself or from the table of defaults
            facts.append("required")
        if key.default_value:
            facts.append(f"default {key.default_value}")
        if key.range:
            facts.append(key.range)
        if key.choices:
            facts.append(" | ".join(key.choices))
        lines.append(f"{indent}- ``{name}`` ({_rst(', '.join(facts))}): {_rst(key.description)}")
    return "\n".join(lines)


# ----------------------------------------------------------------------------------------------------------
# Tables and entries of arrays of tables


class Table:
    """One table of a scenario (``[simulation]``, ``[robot_defaults]``, an entry of ``[[robots]]``): its keys
    are attributes, None while unset. Assigning None, or ``del``, unsets a key; a key the table does not take
    raises :class:`UnknownKeyError`. NumPy scalars and arrays are stored as plain numbers and lists."""

    _table: ClassVar[str] = ""  # the schema's name of the table: "simulation", "robots", "robot_defaults"
    _keys: ClassVar[dict[str, ScenarioKey]] = {}

    def __init__(self, values: Mapping[str, Any] | None = None, /, **keys: Any) -> None:
        object.__setattr__(self, "_values", {})
        for name, value in {**(values or {}), **keys}.items():
            setattr(self, name, value)

    def _where(self) -> str:
        return self._table + "."

    def __getattr__(self, name: str) -> Any:
        if name.startswith("__"):
            raise AttributeError(name)
        if name not in self._keys:
            raise _unknown("", self._where(), name, self._table.removesuffix("[]"))
        return self.__dict__["_values"].get(name)

    def __setattr__(self, name: str, value: Any) -> None:
        if name not in self._keys:
            raise _unknown("", self._where(), name, self._table.removesuffix("[]"))
        values: dict[str, Any] = self.__dict__["_values"]
        if value is None:
            values.pop(name, None)
        else:
            values[name] = _plain(value, self._where() + name)

    def __delattr__(self, name: str) -> None:
        setattr(self, name, None)

    def __dir__(self) -> Iterable[str]:
        return [*super().__dir__(), *self._keys]

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Table) and type(other) is type(self) and self.to_dict() == other.to_dict()

    def __repr__(self) -> str:
        return f"{type(self).__name__}({', '.join(f'{k}={v!r}' for k, v in self.to_dict().items())})"

    def is_set(self, name: str) -> bool:
        """Whether the key ``name`` has a value here (``UnknownKeyError`` for a key the table does not take)."""
        return getattr(self, name) is not None

    def to_dict(self) -> dict[str, Any]:
        """The keys that are set, in the schema's order, as TOML would hold them."""
        values: dict[str, Any] = self.__dict__["_values"]
        return {name: values[name] for name in self._keys if name in values}

    def update(self, values: Mapping[str, Any]) -> None:
        """Sets every key of ``values`` (None unsets one)."""
        for name, value in values.items():
            setattr(self, name, value)


T = TypeVar("T", bound=Table)


def _is_defaults_table(name: str) -> bool:
    return any(key.defaults_path.startswith(name + ".") for key in _GROUPS[name].values())


def _make_table(name: str) -> type[Table]:
    class_name = "".join(part.capitalize() for part in name.split("_"))
    doc = (
        f"The ``[{name}]`` table: {_rst(_TOP_KEYS[name].description)}. Its keys (as attributes, None while "
        f"unset; see :class:`Table`):\n\n{_key_docs(_GROUPS[name], defaults_table=_is_defaults_table(name))}\n"
    )
    namespace = {"__doc__": doc, "__module__": __name__, "_table": name, "_keys": _GROUPS[name]}
    table_class: type[Table] = type(class_name, (Table,), namespace)
    return table_class


_TABLE_CLASSES: dict[str, type[Table]] = {name: _make_table(name) for name in _TABLES}
globals().update({table_class.__name__: table_class for table_class in _TABLE_CLASSES.values()})  # pickle finds them


class Robot(Table):
    """One entry of ``[[robots]]``: ``Robot(position_m=(1.0, 2.0), heading_rad=0.3)``. A key left unset takes
    the value of ``[robot_defaults]``, else the loader's default (:meth:`ScenarioSpec.entry_value`)."""

    _table = "robots[]"


class Obstacle(Table):
    """One entry of ``[[obstacles]]``: ``Obstacle(position_m=(3.0, 5.0))``. A key left unset takes the value of
    ``[obstacle_defaults]``, else the loader's default (:meth:`ScenarioSpec.entry_value`)."""

    _table = "obstacles[]"


_ENTRY_CLASSES: dict[str, type[Table]] = {"robots": Robot, "obstacles": Obstacle}
if sorted(_ENTRY_CLASSES) != sorted(_ARRAYS):
    raise RuntimeError(f"scenario_spec: the schema's arrays of tables are {_ARRAYS}, not {list(_ENTRY_CLASSES)}")
for _array, _cls in _ENTRY_CLASSES.items():
    _cls._keys = _GROUPS[_array]
    _cls.__doc__ = f"{_cls.__doc__}\n\n    Its keys:\n\n{_key_docs(_cls._keys, '    ')}\n"


class EntryList(list[T]):
    """The entries of an array of tables (``spec.robots``): a list that turns each mapping added to it
    (``spec.robots.append({"position_m": [1, 2], "heading_rad": 0.0})``) into its entry class."""

    def __init__(self, entry_class: type[T], items: Iterable[T | Mapping[str, Any]] = ()) -> None:
        self.entry_class = entry_class
        super().__init__(self._entry(item) for item in items)

    def _entry(self, item: T | Mapping[str, Any]) -> T:
        if isinstance(item, self.entry_class):
            return item
        if isinstance(item, Mapping):
            return self.entry_class(item)
        raise ScenarioError(
            f"{self.entry_class._table.replace('[]', '')}: {item!r} is not a {self.entry_class.__name__} "
            "or a mapping of its keys"
        )

    def __reduce__(self) -> tuple[Any, ...]:  # pickle and copy: the entry class first, then the entries
        return (EntryList, (self.entry_class, list(self)))

    def append(self, item: T | Mapping[str, Any]) -> None:
        super().append(self._entry(item))

    def insert(self, index: SupportsIndex, item: T | Mapping[str, Any]) -> None:
        super().insert(index, self._entry(item))

    def extend(self, items: Iterable[T | Mapping[str, Any]]) -> None:
        super().extend(self._entry(item) for item in items)

    def __iadd__(self, items: Iterable[T | Mapping[str, Any]]) -> EntryList[T]:  # type: ignore[override,misc]
        self.extend(items)
        return self

    @overload
    def __setitem__(self, index: SupportsIndex, item: T | Mapping[str, Any]) -> None: ...
    @overload
    def __setitem__(self, index: slice, item: Iterable[T | Mapping[str, Any]]) -> None: ...
    def __setitem__(self, index: Any, item: Any) -> None:
        if isinstance(index, slice):
            super().__setitem__(index, [self._entry(i) for i in item])
        else:
            super().__setitem__(index, self._entry(item))


# ----------------------------------------------------------------------------------------------------------
# The scenario


_PATH_PART = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*)(?:\[(\d+)\])?$")


class ScenarioSpec:
    """A scenario as a mutable Python object, mirroring the TOML format (docs/scenario_format.md).

    Top-level keys (``name``, ``description``) and tables are attributes: ``spec.simulation.dt_s``,
    ``spec.controller.heading_error``, ``spec.safety``, ``spec.domain``, ``spec.uncertainty``,
    ``spec.robot_defaults``, ``spec.obstacle_defaults`` (:class:`Table` objects; assigning a mapping replaces
    one). ``spec.robots`` and ``spec.obstacles`` are lists of :class:`Robot` and :class:`Obstacle`; mappings
    added to them become entries. ``source`` names the spec in messages (the file it was read from).

    Unset keys read as None and stay unset in :meth:`to_toml`, so the loader's defaults apply. Values are
    validated by the C++ loader when the spec is built (:meth:`build`, :meth:`validate`).
    """

    source: str

    def __init__(self, source: str = "<scenario spec>") -> None:
        object.__setattr__(self, "source", source)
        object.__setattr__(self, "_values", {})
        for name in _TABLES:
            object.__setattr__(self, name, _TABLE_CLASSES[name]())
        for name in _ARRAYS:
            object.__setattr__(self, name, EntryList(_ENTRY_CLASSES[name]))

    def __getattr__(self, name: str) -> Any:
        if name.startswith("__"):
            raise AttributeError(name)
        if name in _TOP_VALUES:
            return self.__dict__["_values"].get(name)
        raise _unknown(self.source, "", name, "")

    def __setattr__(self, name: str, value: Any) -> None:
        if name == "source":
            object.__setattr__(self, name, str(value))
        elif name in _TOP_VALUES:
            values: dict[str, Any] = self.__dict__["_values"]
            if value is None:
                values.pop(name, None)
            else:
                values[name] = _plain(value, name)
        elif name in _TABLES:
            table_class = _TABLE_CLASSES[name]
            if isinstance(value, table_class):
                object.__setattr__(self, name, value)
            elif value is None or isinstance(value, Mapping):
                object.__setattr__(self, name, table_class(value or {}))
            else:
                raise ScenarioError(f"{self.source}: {name} = {value!r}: expected a table (a mapping of its keys)")
        elif name in _ARRAYS:
            if isinstance(value, (str, Mapping)) or not isinstance(value, Iterable):
                raise ScenarioError(f"{self.source}: {name} = {value!r}: expected a list of entries")
            object.__setattr__(self, name, EntryList(_ENTRY_CLASSES[name], value))
        else:
            raise _unknown(self.source, "", name, "")

    def __delattr__(self, name: str) -> None:
        setattr(self, name, [] if name in _ARRAYS else None)

    def __dir__(self) -> Iterable[str]:
        return [*super().__dir__(), *_TOP_KEYS]

    def __eq__(self, other: object) -> bool:
        return isinstance(other, ScenarioSpec) and self.to_dict() == other.to_dict()

    def __repr__(self) -> str:
        name = self.__dict__["_values"].get("name")
        counts = ", ".join(f"{len(getattr(self, a))} {a}" for a in _ARRAYS)
        return f"<ScenarioSpec {name!r} from {self.source}: {counts}>"

    # ---- construction

    @classmethod
    def from_dict(cls, document: Mapping[str, Any], source: str = "<scenario spec>") -> ScenarioSpec:
        """A spec from a mapping shaped like the TOML document (tables as mappings, arrays of tables as lists
        of mappings). A key the format does not have raises :class:`UnknownKeyError`; the values are checked
        when the spec is built."""
        spec = cls(source)
        for name, value in document.items():
            if name not in _TOP_KEYS:
                raise _unknown(source, "", name, "")
            if name in _TABLES and not isinstance(value, (Mapping, Table)):
                raise ScenarioError(f"{source}: {name} = {value!r}: expected a table")
            if name in _ARRAYS and not (
                isinstance(value, list) and all(isinstance(v, (Mapping, Table)) for v in value)
            ):
                raise ScenarioError(f"{source}: {name} = {value!r}: expected an array of tables ([[{name}]])")
            if name in _TABLES:
                table = _TABLE_CLASSES[name]()
                for key, item in (value.to_dict() if isinstance(value, Table) else value).items():
                    _set_key(table, key, item, source)
                object.__setattr__(spec, name, table)
            elif name in _ARRAYS:
                entries = []
                for index, item in enumerate(value):
                    entry = _ENTRY_CLASSES[name]()
                    for key, v in (item.to_dict() if isinstance(item, Table) else item).items():
                        _set_key(entry, key, v, source, f"{name}[{index}].")
                    entries.append(entry)
                setattr(spec, name, entries)
            else:
                setattr(spec, name, value)
        return spec

    @classmethod
    def from_text(cls, text: str, source: str = "<scenario text>") -> ScenarioSpec:
        """A spec from TOML text; ``source`` names it in messages. Text that is not TOML raises
        ``ScenarioError`` with the loader's message (file and line)."""
        try:
            document = toml_module().loads(text)
        except ValueError as e:
            try:
                parse_scenario(text, source)  # the loader's own message for the same text
            except ScenarioError as loader_error:
                raise ScenarioError(str(loader_error)) from None
            raise ScenarioError(f"{source}: not valid TOML ({e})") from None
        return cls.from_dict(document, source)

    @classmethod
    def from_toml(
        cls, path: str | os.PathLike[str], overrides: Mapping[str, object] | Sequence[str] | None = None
    ) -> ScenarioSpec:
        """A spec from a scenario file, with ``overrides`` applied as :func:`copulacov.load_scenario` takes
        them (``["robots[0].heading_rad=2.3"]`` or ``{"simulation.t_max_s": 100}``; see :meth:`set`)."""
        source = os.fspath(path)
        try:
            with open(source, encoding="utf-8") as f:
                text = f.read()
        except OSError as e:
            raise ScenarioError(f"{source}: cannot read the scenario ({e.strerror or e})") from None
        except UnicodeDecodeError as e:
            raise ScenarioError(f"{source}: not UTF-8 text ({e.reason} at byte {e.start})") from None
        spec = cls.from_text(text, source)
        if isinstance(overrides, Mapping):
            for key, value in overrides.items():
                spec.set(key, value)
        else:
            for item in overrides or ():
                key, sep, value_text = str(item).partition("=")
                if not sep:
                    raise ScenarioError(f"{source}: override {item!r}: expected KEY=VALUE")
                spec.set(key.strip(), _override_value(value_text.strip()))
        return spec

    def copy(self) -> ScenarioSpec:
        """An independent copy (editing one leaves the other as it was)."""
        return ScenarioSpec.from_dict(self.to_dict(), self.source)

    # ---- editing by key path

    def set(self, path: str, value: Any) -> None:
        """Sets the key at ``path`` as ``--set`` names it: ``"simulation.dt_s"``, ``"robots[0].heading_rad"``,
        ``"name"``, or a whole table (``"safety"``, a mapping). None unsets it. An entry that does not exist
        raises ``ScenarioError``; a key the format does not have, :class:`UnknownKeyError`."""
        parts = path.split(".")
        head = _PATH_PART.match(parts[0])
        if head is None:
            raise ScenarioError(f"{self.source}: {path}: not a key path (e.g. robots[0].heading_rad)")
        name, index = head.group(1), head.group(2)
        if name not in _TOP_KEYS:
            raise _unknown(self.source, "", name, "")
        if len(parts) == 1 and index is None:
            setattr(self, name, value)
            return
        if len(parts) != 2 or (index is None) != (name in _TABLES):
            raise ScenarioError(
                f"{self.source}: {path}: not a key path; "
                f"{'[' + name + '] is an array of tables: robots[0].key' if name in _ARRAYS else 'table.key'}"
            )
        if name in _ARRAYS:
            entries: EntryList[Any] = getattr(self, name)
            if int(index) >= len(entries):
                raise ScenarioError(f"{self.source}: {path}: {name} has {len(entries)} entries")
            _set_key(entries[int(index)], parts[1], value, self.source, f"{name}[{index}].")
        else:
            _set_key(getattr(self, name), parts[1], value, self.source)

    def entry_value(self, entry: Robot | Obstacle, key: str) -> Any:
        """The value ``entry`` resolves to for ``key``, as the loader resolves it: its own, else its table of
        defaults' (``[robot_defaults]``), else the loader's default (:func:`schema_default`), else None."""
        own = getattr(entry, key)
        if own is not None:
            return own
        array = entry._table.removesuffix("[]")
        schema_key = _GROUPS[array][key]
        if schema_key.defaults_path:
            defaults_table, _, defaults_name = schema_key.defaults_path.rpartition(".")
            shared = getattr(getattr(self, defaults_table), defaults_name)
            if shared is not None:
                return shared
        return schema_default(schema_key.path)

    # ---- output

    def to_dict(self) -> dict[str, Any]:
        """The spec as the TOML document holds it: only what is set, in the schema's order (plain Python)."""
        out: dict[str, Any] = {}
        for name in _TOP_KEYS:
            if name in _TOP_VALUES:
                value = self.__dict__["_values"].get(name)
                if value is not None:
                    out[name] = value
            elif name in _TABLES:
                table = getattr(self, name).to_dict()
                if table:
                    out[name] = table
            else:
                entries = [entry.to_dict() for entry in getattr(self, name)]
                if entries:
                    out[name] = entries
        return out

    def to_toml(self) -> str:
        """The spec as TOML text (every float written as its shortest repr, which reads back to the same
        double)."""
        return tomli_w.dumps(self.to_dict())

    def build(self) -> Scenario:
        """The compiled, validated :class:`copulacov.Scenario`: :meth:`to_toml` read by the C++ loader, which
        raises ``ScenarioError`` with its message (naming ``source``, the key, the value and why)."""
        text = self.to_toml()
        try:
            return parse_scenario(text, self.source)
        except ScenarioError as e:
            # The loader's line numbers are those of the generated text, which the user never saw.
            raise ScenarioError(
                re.sub(rf"^{re.escape(self.source)}:\d+(:\d+)?: ", f"{self.source}: ", str(e))
            ) from None

    def validate(self) -> None:
        """Raises ``ScenarioError`` (the loader's message) unless the spec builds into a valid scenario."""
        self.build()


def _set_key(table: Table, key: str, value: Any, source: str, where: str | None = None) -> None:
    if key not in table._keys:
        raise _unknown(source, where if where is not None else table._where(), key, table._table.removesuffix("[]"))
    setattr(table, key, value)


def _override_value(text: str) -> Any:
    """The value of a ``KEY=VALUE`` override: TOML (``2.3``, ``"frank"``, ``[1, 2]``), else the text itself
    (``map_sharing=all``), as the loader reads one."""
    try:
        return toml_module().loads("v = " + text)["v"]
    except ValueError:
        return text
