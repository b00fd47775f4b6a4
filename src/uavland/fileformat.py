"""The text side of input files: YAML / JSON parsing, the YAML dumper, one-line errors.

Knows no uavland model: :mod:`uavland.scenario` validates what :func:`parse_document` /
:func:`read_document` return and turns pydantic's errors into one :class:`InputError` with
:func:`format_validation_error`, whose ``str`` is a single line ``path: problem``.
YAML follows YAML 1.2 for floats (``1e-8`` is a number) and rejects duplicate keys.
"""

from __future__ import annotations

import contextlib
import difflib
import json
import math
import os
import re
import typing
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path

import yaml
from pydantic import BaseModel, ValidationError

from uavland.atomic import already_exists, atomic_write, os_error_reason, probe_output

__all__ = [
    "InputError",
    "FieldError",
    "suggest",
    "parse_document",
    "read_document",
    "dump_yaml",
    "dump_json",
    "format_validation_error",
    "atomic_write_text",
    "kind_of",
    "writing",
    "check_writable",
]


class FieldError(ValueError):
    """A value that fails a check of its own; ``path`` names the field, ``problem`` says why.

    Raised inside validators; :func:`format_validation_error` reports it under its own path.
    """

    def __init__(self, path: str, problem: str):
        self.path = path
        self.problem = problem
        super().__init__(f"{path}: {problem}")


class InputError(ValueError):
    """Bad user input: ``path`` names the field (or the file), ``problem`` says what is wrong.

    ``str(err)`` is one line, ``"path: problem"``.
    """

    def __init__(self, path: str, problem: str):
        self.path = path
        self.problem = problem
        super().__init__(f"{path}: {problem}" if path else problem)


def suggest(word: str, choices: Sequence[str]) -> str:
    """`` (did you mean 'x'?)`` for the closest of ``choices``, or an empty string."""
    match = difflib.get_close_matches(word, list(choices), n=1, cutoff=0.6)
    return f" (did you mean {match[0]!r}?)" if match else ""


# -- YAML -------------------------------------------------------------------------------------
class _Loader(getattr(yaml, "CSafeLoader", yaml.SafeLoader)):
    """SafeLoader that rejects duplicate keys and reads ``1e-8`` as a float (YAML 1.2 style;
    PyYAML's YAML 1.1 rules would read it as the string "1e-8")."""


_FLOAT_12 = re.compile(
    r"""^(?:[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?(?:[eE][-+]?[0-9]+)?
    |[-+]?\.[0-9_]+(?:[eE][-+]?[0-9]+)?
    |[-+]?\.(?:inf|Inf|INF)
    |\.(?:nan|NaN|NAN))$""",
    re.VERBOSE,
)
_Loader.add_implicit_resolver("tag:yaml.org,2002:float", _FLOAT_12, list("-+0123456789."))


def _construct_mapping(loader: _Loader, node: yaml.MappingNode, deep: bool = False) -> dict:
    seen: dict = {}
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=deep)
        if key in seen:
            mark = key_node.start_mark
            raise InputError(
                f"line {mark.line + 1}", f"duplicate key {key!r} (first on line {seen[key]})"
            )
        seen[key] = key_node.start_mark.line + 1
    return loader.construct_mapping(node, deep=deep)


_Loader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)


class _Dumper(getattr(yaml, "CSafeDumper", yaml.SafeDumper)):
    """Block-style mappings, flow-style lists of numbers: ``position: [30, 20, 100]``."""


def _represent_list(dumper: _Dumper, data: list) -> yaml.Node:
    flow = all(isinstance(v, (int, float)) for v in data)
    return dumper.represent_sequence("tag:yaml.org,2002:seq", data, flow_style=flow)


def _represent_float(dumper: _Dumper, value: float) -> yaml.Node:
    # Shortest exact text; integral values without ".0" (they load back as the same float).
    if math.isfinite(value) and value == int(value) and abs(value) < 1e15:
        return dumper.represent_int(int(value))
    return dumper.represent_float(value)


_Dumper.add_representer(list, _represent_list)
_Dumper.add_representer(tuple, _represent_list)
_Dumper.add_representer(float, _represent_float)


def dump_yaml(data: object, header: str = "") -> str:
    """YAML text of plain data (block mappings, flow lists of numbers), after ``header``."""
    return header + yaml.dump(data, Dumper=_Dumper, sort_keys=False, width=100)


def dump_json(data: object) -> str:
    """JSON text (2-space indent, trailing newline)."""
    return json.dumps(data, indent=2) + "\n"


# -- validation errors ------------------------------------------------------------------------
def _models_in(annotation: object) -> list[type[BaseModel]]:
    """The pydantic models inside an annotation (``Pair``, ``list[Pair]``, ``X | Y | None``)."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return [annotation]
    found: list[type[BaseModel]] = []
    for arg in typing.get_args(annotation):
        found += [m for m in _models_in(arg) if m not in found]
    return found


def _model_in(annotation: object) -> type[BaseModel] | None:
    """The first pydantic model inside an annotation, or None."""
    models = _models_in(annotation)
    return models[0] if models else None


def _tagged(models: list[type[BaseModel]], tag: object) -> type[BaseModel] | None:
    """The member of a discriminated union whose ``kind`` is ``tag`` (pydantic puts the tag
    in the error's loc), or None."""
    for m in models:
        field = m.model_fields.get("kind")
        if field is not None and field.default == tag:
            return m
    return None


def _clean_loc(loc: tuple, root: type[BaseModel]) -> tuple[str, type[BaseModel] | None]:
    """pydantic's loc -> ``pairs[1].uav.position[2]`` and the model that owns the last key.

    Union member tags that pydantic inserts (``function-after[...]``, ``tuple[...]``, the
    ``kind`` of a discriminated union) are dropped: they are not keys the user wrote.
    """
    text = ""
    model: type[BaseModel] | None = root
    members: list[type[BaseModel]] = [root]
    parent: type[BaseModel] | None = root
    for part in loc:
        if isinstance(part, int):
            text += f"[{part}]"
            continue
        tagged = _tagged(members, part) if len(members) > 1 else None
        if tagged is not None:
            model, members = tagged, [tagged]
        elif model is not None and part in model.model_fields:
            text += f".{part}" if text else part
            parent = model
            members = _models_in(model.model_fields[part].annotation)
            model = members[0] if members else None
        elif model is not None:  # an unknown key of a model: keep it, the error names it
            text += f".{part}" if text else part
            parent = model
            model, members = None, []
        # else: a union tag inside a leaf field; skip
    return text, parent


def _short(value: object, limit: int = 40) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _problem(err: dict) -> str:
    kind = err["type"]
    value = err.get("input")
    ctx = err.get("ctx") or {}
    if isinstance(value, float) and not math.isfinite(value):
        return f"must be a finite number, got {value}"
    if kind == "greater_than":
        return f"must be greater than {ctx.get('gt', 0):g}, got {_short(value)}"
    if kind in ("float_type", "float_parsing", "int_type", "int_parsing"):
        return f"expected a number, got {_short(value)}"
    if kind in ("tuple_type", "list_type"):
        return f"expected a list, got {_short(value)}"
    if kind in ("model_type", "dict_type", "model_attributes_type"):
        return f"expected a mapping, got {_short(value)}"
    if kind == "string_type":
        return f"expected a string, got {_short(value)}"
    if kind == "too_short" and ctx.get("min_length") == 1 and _got(value) == "0":
        return "must not be empty"
    if kind == "too_short" or kind == "too_long":
        return f"expected {_length_words(ctx)}, got {_got(value)}"
    if kind == "value_error":
        return str(ctx.get("error", err["msg"])).removeprefix("Value error, ")
    return err["msg"][:1].lower() + err["msg"][1:]


def _length_words(ctx: dict) -> str:
    if "min_length" in ctx and "max_length" not in ctx:
        return f"at least {ctx['min_length']} item(s)"
    if "max_length" in ctx and "min_length" not in ctx:
        return f"at most {ctx['max_length']} item(s)"
    return "a different number of items"


def _got(value: object) -> str:
    if isinstance(value, (list, tuple, dict)):
        return f"{len(value)}"
    return _short(value)


def _is_number(value: object) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _relevant(errors: list[dict], root: type[BaseModel]) -> list[dict]:
    """Drop the union branch that the input plainly was not meant for: for ``beta: -1`` the
    list branch's "expected a list"; for ``beta: [1, -2]`` the scalar branch's complaint.
    Only errors that share their field with another error are dropped."""
    fields = [_clean_loc(tuple(e["loc"]), root)[0].split("[")[0] for e in errors]
    keep = []
    for err, field in zip(errors, fields, strict=True):
        value = err.get("input")
        shared = fields.count(field) > 1
        if shared and err["type"] == "float_type" and isinstance(value, (list, tuple)):
            continue
        if shared and err["type"] in ("tuple_type", "list_type") and _is_number(value):
            continue
        keep.append(err)
    return keep or errors


def format_validation_error(exc: ValidationError, root: type[BaseModel]) -> InputError:
    """The first problem of a pydantic ``ValidationError`` on model ``root``, as one InputError."""
    errors = _relevant(exc.errors(), root)
    # A misspelt key shows up twice, as an unknown key and as a missing one: name the typo.
    errors.sort(key=lambda e: e["type"] != "extra_forbidden")
    err = errors[0]
    cause = (err.get("ctx") or {}).get("error")
    if isinstance(cause, FieldError):
        return InputError(cause.path, cause.problem)
    loc = tuple(err["loc"])
    path, parent = _clean_loc(loc, root)
    if err["type"] == "extra_forbidden":
        key = str(loc[-1])
        allowed = list(parent.model_fields) if parent is not None else []
        hint = suggest(key, allowed)
        if not hint and allowed:
            hint = f" (allowed: {', '.join(allowed)})"
        return InputError(path, f"unknown key {key!r}{hint}")
    if err["type"] == "missing" and loc and isinstance(loc[-1], int):
        # A fixed-length vector given too few values: pydantic names the first missing index.
        parent_path = path[: path.rfind("[")]
        return InputError(parent_path, f"expected 3 values, got {_got(err.get('input'))}")
    if err["type"] == "too_long" and isinstance(err.get("input"), (list, tuple)):
        return InputError(path, f"expected 3 values, got {len(err['input'])}")
    if err["type"] == "missing":
        return InputError(path, "required key missing")
    if err["type"] in ("union_tag_invalid", "union_tag_not_found"):
        ctx = err.get("ctx") or {}
        key = str(ctx.get("discriminator", "kind")).strip("'")
        choices = str(ctx.get("expected_tags", "")).replace("'", "")
        tag = ctx.get("tag")
        what = f"unknown {key} {tag!r}" if tag is not None else f"{key} missing"
        return InputError(f"{path}.{key}" if path else key, f"{what}; choose one of: {choices}")
    return InputError(path or "scenario", _problem(err))


# -- documents in ----------------------------------------------------------------------------
def _json_object(pairs: list[tuple[str, object]]) -> dict:
    seen: dict = {}
    for key, value in pairs:
        if key in seen:
            raise InputError("JSON", f"duplicate key {key!r}")
        seen[key] = value
    return seen


def kind_of(value: object) -> str:
    """'a string', 'a list', 'a number' ...: what a value is, for error messages."""
    if isinstance(value, str):
        return "a string"
    if isinstance(value, (list, tuple)):
        return "a list"
    if _is_number(value):
        return "a number"
    return f"a {type(value).__name__}"


def parse_document(
    text: str,
    fmt: str = "yaml",
    source: str = "<text>",
    expected: str = "keys (name, workspace, pairs ...)",
) -> Mapping:
    """The mapping in YAML or JSON text (``fmt`` "yaml" or "json"); problems as InputError.
    ``expected`` says what the mapping holds, for the error on a document that is not one."""
    try:
        if fmt == "json":
            data = json.loads(text, object_pairs_hook=_json_object)
        else:
            data = yaml.load(text, Loader=_Loader)  # noqa: S506 - a SafeLoader subclass
    except InputError as exc:  # duplicate key
        raise InputError(source, f"{exc.path}: {exc.problem}") from None
    except json.JSONDecodeError as exc:
        where = f"line {exc.lineno}, column {exc.colno}"
        raise InputError(source, f"{where}: JSON syntax error: {exc.msg}") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}, column {mark.column + 1}: " if mark else ""
        what = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise InputError(source, f"{where}YAML syntax error: {what}") from None
    if not isinstance(data, Mapping):
        kind = "an empty file" if data is None else kind_of(data)
        raise InputError(source, f"expected a mapping of {expected}, got {kind}")
    return data


def read_document(path: str | os.PathLike) -> Mapping:
    """The mapping in a file: ``.json`` read as JSON, anything else as YAML (JSON is YAML too)."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError(str(path), "no such file") from None
    except IsADirectoryError:
        raise InputError(str(path), "is a directory, not a scenario file") from None
    except UnicodeDecodeError:
        raise InputError(str(path), "not a text file (UTF-8)") from None
    except OSError as exc:
        raise InputError(str(path), f"cannot read: {exc.strerror or exc}") from None
    fmt = "json" if path.suffix.lower() == ".json" else "yaml"
    return parse_document(text, fmt, source=str(path))


def atomic_write_text(path: str | os.PathLike, text: str) -> Path:
    """Write ``text`` to ``path`` through a temporary file in the same folder, then rename."""
    return atomic_write(path, lambda fh: fh.write(text), binary=False)


@contextlib.contextmanager
def writing(
    path: str | os.PathLike, label: str = "--out", *, kind: str = "folder", probe: bool = False
) -> Iterator[None]:
    """Turn an ``OSError`` raised while writing ``path`` into one :class:`InputError` line.

    ``error: --out: cannot write runs/x: read-only file system``, or, when ``path`` itself
    appeared meanwhile (another process won the race),
    ``error: --out: runs/x already exists; choose a new folder`` (``kind`` names what).
    The writers clean up their own temp files; this only words the error. ``probe``: first
    check that ``path`` can be created (:func:`uavland.atomic.probe_output`, which makes its
    missing parents), so that a long computation does not end in the error.
    """
    try:
        if probe:
            probe_output(path)
        yield
    except OSError as exc:
        if already_exists(exc, path):
            raise InputError(label, f"{path} already exists; choose a new {kind}") from None
        raise InputError(label, f"cannot write {path}: {os_error_reason(exc)}") from None


def check_writable(path: str | os.PathLike, label: str = "--out", *, kind: str = "folder") -> None:
    """:func:`writing` with ``probe`` and nothing inside: an :class:`InputError` now if
    ``path`` could not be written (its missing parents are made)."""
    with writing(path, label, kind=kind, probe=True):
        pass
