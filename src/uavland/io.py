"""Files in and out: scenario files (YAML/JSON), one-line input errors, run folders.

Scenario files
    YAML or JSON with the schema of :class:`uavland.scenario.Scenario` (``uavland schema``
    prints it). :func:`load_scenario` reads one and turns every problem (missing file, YAML
    syntax, unknown key, wrong type, a body inside an obstacle ...) into one
    :class:`InputError` whose ``str`` is a single line ``path: problem``.
    :func:`scenario_to_yaml` writes the fully resolved scenario (defaults filled in) so that
    ``load -> dump -> load -> dump`` is the identity on the text.

Run folders
    :func:`atomic_dir` builds a folder under a temporary name next to its destination and
    renames it into place only when everything inside was written; an exception or Ctrl-C
    removes it. :func:`trajectory_columns` defines the columns of ``trajectory.csv`` and
    ``trajectory.parquet``.
"""

from __future__ import annotations

import contextlib
import difflib
import hashlib
import json
import math
import os
import re
import shutil
import tempfile
import typing
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path

import numpy as np
import yaml
from pydantic import BaseModel, ValidationError

from uavland.atomic import atomic_write
from uavland.scenario import Scenario, ScenarioError

__all__ = [
    "InputError",
    "load_scenario",
    "parse_scenario",
    "scenario_from_data",
    "scenario_to_yaml",
    "scenario_to_json",
    "scenario_sha256",
    "save_scenario",
    "scenario_schema",
    "format_validation_error",
    "suggest",
    "atomic_dir",
    "atomic_write_text",
    "trajectory_columns",
    "write_trajectory_csv",
    "write_trajectory_parquet",
    "read_trajectory_csv",
]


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


# -- validation errors ------------------------------------------------------------------------
def _model_in(annotation: object) -> type[BaseModel] | None:
    """The pydantic model inside an annotation (``Pair``, ``list[Pair]``, ``X | None``)."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation
    for arg in typing.get_args(annotation):
        found = _model_in(arg)
        if found is not None:
            return found
    return None


def _clean_loc(loc: tuple) -> tuple[str, type[BaseModel] | None]:
    """pydantic's loc -> ``pairs[1].uav.position[2]`` and the model that owns the last key.

    Union member tags that pydantic inserts (``function-after[...]``, ``tuple[...]``) are
    dropped: they are not keys the user wrote.
    """
    text = ""
    model: type[BaseModel] | None = Scenario
    parent: type[BaseModel] | None = Scenario
    for part in loc:
        if isinstance(part, int):
            text += f"[{part}]"
            continue
        if model is not None and part in model.model_fields:
            text += f".{part}" if text else part
            parent = model
            model = _model_in(model.model_fields[part].annotation)
        elif model is not None:  # an unknown key of a model: keep it, the error names it
            text += f".{part}" if text else part
            parent = model
            model = None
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


def _relevant(errors: list[dict]) -> list[dict]:
    """Drop the union branch that the input plainly was not meant for: for ``beta: -1`` the
    list branch's "expected a list"; for ``beta: [1, -2]`` the scalar branch's complaint.
    Only errors that share their field with another error are dropped."""
    fields = [_clean_loc(tuple(e["loc"]))[0].split("[")[0] for e in errors]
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


def format_validation_error(exc: ValidationError) -> InputError:
    """The first problem of a pydantic ``ValidationError`` on a Scenario, as one InputError."""
    errors = _relevant(exc.errors())
    # A misspelt key shows up twice, as an unknown key and as a missing one: name the typo.
    errors.sort(key=lambda e: e["type"] != "extra_forbidden")
    err = errors[0]
    cause = (err.get("ctx") or {}).get("error")
    if isinstance(cause, ScenarioError):
        return InputError(cause.path, cause.problem)
    loc = tuple(err["loc"])
    path, parent = _clean_loc(loc)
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
    return InputError(path or "scenario", _problem(err))


# -- scenarios in and out ---------------------------------------------------------------------
def _check_law(scenario: Scenario) -> None:
    from uavland.model.control import LAWS

    law = scenario.simulation.law
    if law not in LAWS:
        raise InputError("simulation.law", unknown_law(law))


def unknown_law(law: str) -> str:
    """The problem text for a law name that is not registered."""
    from uavland.model.control import LAWS

    hint = suggest(law, list(LAWS))
    return f"unknown law {law!r}" + (hint or f"; choose one of: {', '.join(sorted(LAWS))}")


def scenario_from_data(data: object) -> Scenario:
    """Validate parsed file content (a mapping) into a Scenario; every problem is InputError."""
    if not isinstance(data, Mapping):
        kind = "nothing" if data is None else _kind(data)
        raise InputError(
            "scenario", f"expected a mapping of keys (name, workspace, pairs ...), got {kind}"
        )
    try:
        scenario = Scenario.model_validate(dict(data))
    except ValidationError as exc:
        raise format_validation_error(exc) from None
    except ScenarioError as exc:
        raise InputError(exc.path, exc.problem) from None
    _check_law(scenario)
    return scenario


def _json_object(pairs: list[tuple[str, object]]) -> dict:
    seen: dict = {}
    for key, value in pairs:
        if key in seen:
            raise InputError("JSON", f"duplicate key {key!r}")
        seen[key] = value
    return seen


def _kind(value: object) -> str:
    if isinstance(value, str):
        return "a string"
    if isinstance(value, (list, tuple)):
        return "a list"
    if _is_number(value):
        return "a number"
    return f"a {type(value).__name__}"


def parse_scenario(text: str, fmt: str = "yaml", source: str = "<text>") -> Scenario:
    """A Scenario from YAML or JSON text (``fmt`` "yaml" or "json")."""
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
        kind = "an empty file" if data is None else _kind(data)
        raise InputError(
            source, f"expected a mapping of keys (name, workspace, pairs ...), got {kind}"
        )
    return scenario_from_data(data)


def load_scenario(path: str | os.PathLike) -> Scenario:
    """Read a scenario file: ``.json`` as JSON, anything else as YAML (JSON is YAML too)."""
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
    return parse_scenario(text, fmt, source=str(path))


def _resolved(scenario: Scenario) -> dict:
    # Every default filled in; per-pair gain overrides that were not given are left out.
    return scenario.model_dump(mode="json", exclude_none=True)


_YAML_HEADER = """\
# uavland scenario file (YAML; JSON with the same keys works too).
# Lengths in metres, velocities in m/s, times in seconds. The box is [0, eta_i] per axis.
# Gains (Table I defaults): beta UAV-walls, gamma platform-walls, alpha UAV-obstacles,
# varsigma platform-obstacles, zeta UAV-UAV, psi platform-platform, delta_uav and
# delta_platform the damping (x, y, z). Each may be one number or one per wall (6),
# obstacle (q) or pair (n); pairs[i].gains overrides them for pair i.
# Check with `uavland scenario validate FILE`, run with `uavland run FILE`.
"""


def scenario_to_yaml(scenario: Scenario, *, header: bool = True) -> str:
    """The resolved scenario as YAML text; loading it gives back an equal Scenario."""
    body = yaml.dump(_resolved(scenario), Dumper=_Dumper, sort_keys=False, width=100)
    return (_YAML_HEADER if header else "") + body


def scenario_to_json(scenario: Scenario) -> str:
    """The resolved scenario as JSON text (2-space indent, trailing newline)."""
    return json.dumps(_resolved(scenario), indent=2) + "\n"


def scenario_sha256(scenario: Scenario) -> str:
    """sha256 of the canonical JSON of the resolved scenario (sorted keys, no spaces)."""
    text = json.dumps(_resolved(scenario), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


def atomic_write_text(path: str | os.PathLike, text: str) -> Path:
    """Write ``text`` to ``path`` through a temporary file in the same folder, then rename."""
    return atomic_write(path, lambda fh: fh.write(text), binary=False)


def save_scenario(scenario: Scenario, path: str | os.PathLike) -> Path:
    """Write the resolved scenario to ``path`` (JSON for ``.json``, YAML otherwise), atomically."""
    path = Path(path)
    text = (
        scenario_to_json(scenario) if path.suffix.lower() == ".json" else scenario_to_yaml(scenario)
    )
    return atomic_write_text(path, text)


def scenario_schema() -> dict:
    """The JSON Schema of scenario files, generated from the pydantic models."""
    schema = Scenario.model_json_schema()
    schema["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    schema.setdefault("title", "uavland scenario")
    return schema


# -- run folders ------------------------------------------------------------------------------
@contextlib.contextmanager
def atomic_dir(final: str | os.PathLike) -> Iterator[Path]:
    """Yield a fresh temporary folder next to ``final``; rename it to ``final`` on success.

    On any exception, KeyboardInterrupt and SystemExit included, the temporary folder is
    removed and ``final`` is never created. ``final`` must not exist.
    """
    final = Path(final)
    final.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(dir=final.parent, prefix=f".{final.name}.", suffix=".tmp"))
    try:
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o777 & ~umask)  # mkdtemp makes it 0700; a run folder is ordinary
        yield tmp
        os.rename(tmp, final)  # fails (and cleans up) if final appeared meanwhile
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def trajectory_columns(result) -> dict[str, np.ndarray]:
    """The columns of ``trajectory.csv`` / ``trajectory.parquet``, each (T,) float64.

    ``t``; ``lyapunov`` L(t) of eq. (14); ``lyapunov_rate`` dL/dt; ``dissipation``
    -sum(delta v^2); for each pair i (0-based, as in the scenario file):
    ``uav{i}_x, _y, _z, _vx, _vy, _vz``, ``platform{i}_x ... _vz``, ``landing_error{i}`` (m,
    UAV centre to its landing point) and ``target_distance{i}`` (m, platform centre to its
    target centre); then ``clearance_<kind>`` (m, smallest surface gap of that kind; NaN when
    there is nothing of that kind) for kind in uav_wall, uav_obstacle, uav_uav,
    platform_wall, platform_obstacle, platform_platform.
    """
    cols: dict[str, np.ndarray] = {
        "t": result.t,
        "lyapunov": result.lyapunov,
        "lyapunov_rate": result.lyapunov_rate,
        "dissipation": result.dissipation,
    }
    err = result.landing_error
    dist = result.target_distance
    for i in range(result.n):
        for body, pos, vel in (
            ("uav", result.uav_pos, result.uav_vel),
            ("platform", result.platform_pos, result.platform_vel),
        ):
            for a, axis in enumerate("xyz"):
                cols[f"{body}{i}_{axis}"] = pos[:, i, a]
            for a, axis in enumerate("xyz"):
                cols[f"{body}{i}_v{axis}"] = vel[:, i, a]
        cols[f"landing_error{i}"] = err[:, i]
        cols[f"target_distance{i}"] = dist[:, i]
    for kind, values in result.clearance.items():
        cols[f"clearance_{kind}"] = values
    return {k: np.ascontiguousarray(v, dtype=float) for k, v in cols.items()}


def write_trajectory_csv(columns: Mapping[str, np.ndarray], path: str | os.PathLike) -> Path:
    """CSV with a header row; numbers with 17 significant digits (exact float64 round trip)."""
    path = Path(path)
    names = list(columns)
    table = np.column_stack([columns[k] for k in names])
    with open(path, "w", encoding="utf-8", newline="") as fh:
        np.savetxt(fh, table, delimiter=",", header=",".join(names), comments="", fmt="%.17g")
    return path


def read_trajectory_csv(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """Read a file written by :func:`write_trajectory_csv` back into columns."""
    with open(path, encoding="utf-8") as fh:
        names = fh.readline().strip().split(",")
        table = np.loadtxt(fh, delimiter=",", ndmin=2)
    return {k: table[:, j] for j, k in enumerate(names)}


def write_trajectory_parquet(columns: Mapping[str, np.ndarray], path: str | os.PathLike) -> Path:
    """The same columns as a Parquet file (pyarrow, float64)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    path = Path(path)
    pq.write_table(pa.table(dict(columns)), path)
    return path
