"""The job file format (TOML) and how a job's motion entries resolve to motions.

A job file holds the keys of :class:`~engine.jobspec.JobSpec` at the top level, the GA parameters in a
``[ga]`` table, the stability settings in a ``[sim]`` table and the objective's options in ``[objective]``::

    experiment = "custom"                  # optional (default "custom"); a free label of the job family
    label = "arms, separated"              # optional
    method = "separated"                   # similarity | mixed | separated | pareto
    teacher = "hoap2"                      # optional (default hoap2); any robot found (imitate robots)
    student = "khr2hv"                     # optional (default khr2hv); any robot found
    train = ["arm_raise_rotate"]           # library motion names or motion files
    test = ["arm_test_reach"]
    stability = []                         # optional; empty: the training motions
    teacher_joints = ["larm_joint_1", "larm_joint_2", "rarm_joint_1", "rarm_joint_2"]
    student_joints = ["Left_Shoulder", "Left_Arm1", "Right_Shoulder", "Right_Arm1"]
    generations = 200
    stability_generations = 30
    seed = 1
    keep_every = 10                        # optional: keep the population of every 10th generation

    [ga]
    population = 60
    mutation_rate = 0.1

    [sim]
    timestep_s = 0.005
    fall_fraction = 0.6

    [objective]                            # optional: the similarity options and stability score
    prior = "naive"                        # naive | zero: the matrix the pull goes toward
    prior_cv = true                        # its weight by cross-validation over the training motions
    stationary_weight = 1.0
    balance = "margin"                     # time | margin: the stability score (docs/stability.md)
    robustness = 2                         # also on 2 perturbed robots, the worst counts

**Motion entries** are resolved by :func:`motions.io.find_motion` (through :func:`motions.io.job_motion`):
built-in or user-library names (``arm_raise_rotate``) or paths of motion files (anything with a ``/`` or a
motion-file suffix: ``.json``, ``.csv``, ``.npz``, ``.rcb``), relative to the job file. A file entry names
the teacher motion (any format ``motions.io.load_motion`` reads: imitate's JSON/CSV/NPZ, HOAP-2 CSV, RCB);
its ideal student imitation is the file next to it with the student's name in place of the teacher's
(``wave.hoap2.json`` -> ``wave.khr2hv.json``, the library's naming). A test or stability
motion needs no ideal; a training motion does. A built-in motion for a robot the library has no files
for (an added robot) is retargeted from the motion's source version (:mod:`motions.retarget_cache`, cached).
Paths are stored absolute in the queued job, so the daemon finds them whatever its working directory.

Errors name the file, the line and the key (``job.toml:7: generations must be in [1, 100000], got 0``).
"""

from __future__ import annotations

import dataclasses
import re
import tomllib
import typing
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from engine.contract import robot_names
from engine.ga import GAConfig
from engine.jobspec import JobSpec, JobSpecError, ObjectiveSettings, SimSettings
from engine.tomltypes import matches, type_name
from motions.io import is_motion_path, job_motion
from motions.limits import read_bounded, short_repr

MOTION_KEYS: tuple[str, ...] = ("train", "test", "stability")
SUBMIT_KEYS: tuple[str, ...] = ("keep_every",)
"""Keys of a job file that are about queueing, not the run (not part of the JobSpec)."""


MAX_JOB_FILE_BYTES = 1024 * 1024
"""Largest job file read (bytes); a job file is a screenful of keys."""
MAX_LIST_ENTRIES = 1000
"""Most entries in one list of a job file (motions, joints)."""
MAX_STRING_CHARS = 4096
"""Longest string in a job file (a path: Linux's PATH_MAX)."""
MAX_NESTING = 32
"""Deepest nesting of arrays and inline tables read (Python's TOML parser recurses per level)."""
INT64 = 2**63
"""Integers in a job file lie in ``[-2**63, 2**63)``, what SQLite and numpy hold."""


class JobFileError(JobSpecError):
    """A job file that cannot be read, is not valid TOML, or describes an invalid job."""


@dataclass(frozen=True)
class JobFile:
    """A parsed job file: the job and the queueing settings."""

    spec: JobSpec
    keep_every: int | None
    source: str
    cv: Any = None  # an engine.cv.CvSpec when the file says kind = "cv" (``spec`` is then its template job)
    key_lines: dict[tuple[str, str], int] = dataclasses.field(default_factory=dict, compare=False)
    """``(table, key) -> line`` of the file's keys (:func:`key_lines`), to place errors found later."""

    def locate(self, message: str) -> str:
        """``message`` prefixed with the file and the line of the motion or joint key it is about."""
        for key in (*MOTION_KEYS, "teacher_joints", "student_joints"):
            entries = getattr(self.spec, key if key != "stability" else "stability_motions", ())
            line = self.key_lines.get(("", key))
            if line and any(str(e) in message or Path(str(e)).name in message for e in entries):
                return f"{self.source}:{line}: {key}: {message}"
        return f"{self.source}: {message}"


# ---------------------------------------------------------------------------------------------- motions
def check_motions(spec: JobSpec, job_file: JobFile | None = None) -> None:
    """Load every motion and joint the job names, as its worker will (raises with a message that says what is
    wrong, placed in ``job_file`` when the job came from one); used before queueing so that a bad job is
    never queued."""
    from engine.evolution import Evolution

    try:
        Evolution(spec, source=job_motion)
    except (KeyError, ValueError, OSError) as e:
        message = str(e.args[0]) if isinstance(e, KeyError) and e.args else str(e)
        if job_file is not None:
            raise JobFileError(job_file.locate(message)) from None
        if isinstance(e, KeyError):
            raise JobSpecError(message) from None
        raise


# ---------------------------------------------------------------------------------------------- TOML
_HEADER = re.compile(r"^\s*\[\s*([A-Za-z0-9_.\-\"' ]+?)\s*\]\s*(#.*)?$")
_KEY = re.compile(r"^\s*([A-Za-z0-9_\-.\"' ]+?)\s*=")
_AT = re.compile(r"\s*\(at (?:line (\d+), column (\d+)|end of document)\)\s*$")


def key_lines(text: str) -> dict[tuple[str, str], int]:
    """``(table, key) -> line`` (1-based) of each key's first assignment; the top-level table is ``""``."""
    out: dict[tuple[str, str], int] = {}
    table = ""
    for n, line in enumerate(text.splitlines(), start=1):
        m = _HEADER.match(line)
        if m:
            table = m.group(1).replace('"', "").replace("'", "").strip()
            out.setdefault((table, ""), n)
            continue
        m = _KEY.match(line)
        if m:
            parts = [p.strip().strip("\"'") for p in m.group(1).split(".")]
            tbl = ".".join([table, *parts[:-1]]).strip(".")
            out.setdefault((tbl, parts[-1]), n)
    return out


_TABLES: dict[str, type] = {"": JobSpec, "ga": GAConfig, "sim": SimSettings, "objective": ObjectiveSettings}


class _Located:
    """Builds ``file:line: message`` errors from the key positions of one job file."""

    def __init__(self, source: str, text: str) -> None:
        self.source = source
        self.lines = key_lines(text)

    def at(self, table: str, key: str) -> str:
        line = self.lines.get((table, key)) or self.lines.get((table, ""))
        if not line:  # a key that is a table ([key] or [key.sub]): the line of its first header
            name = f"{table}.{key}" if table else key
            line = min((n for (t, k),
                        n in self.lines.items() if not k and (t == name or t.startswith(name + "."))),
                       default=0)
        return f"{self.source}:{line}" if line else self.source

    def error(self, table: str, key: str, message: str) -> JobFileError:
        where = f"[{table}] " if table else ""
        return JobFileError(f"{self.at(table, key)}: {where}{key}: {message}")


def _check_types(data: dict[str, Any], loc: _Located) -> None:
    for table, cls in _TABLES.items():
        values = data if not table else data.get(table, {})
        if table and not isinstance(values, dict):
            raise loc.error("", table, f"must be a table ([{table}]), got {short_repr(values)}")
        hints = typing.get_type_hints(cls)
        fields = {f.name for f in dataclasses.fields(cls)}
        for key, value in values.items():
            if not table and key in (*_TABLES, *SUBMIT_KEYS):
                continue
            if key not in fields:
                valid = sorted(fields - set(_TABLES)) if not table else sorted(fields)
                raise loc.error(table, key,
                                f"unknown key; valid keys{' of [' + table + ']' if table else ''}: "
                                            f"{', '.join(valid)}")
            if not matches(value, hints[key]):
                raise loc.error(table, key, f"expected {type_name(hints[key])}, got {short_repr(value)}")


def _locate_problem(problem: str) -> tuple[str, str] | None:
    """``(table, key)`` that a JobSpec/GAConfig/SimSettings problem message is about, if it says."""
    m = re.match(r"\s*(?:invalid GA configuration:\s*)?(sim\.|objective\.)?([a-z_]+)", problem)
    if not m:
        return None
    key = m.group(2)
    if m.group(1):
        return m.group(1)[:-1], key
    if "GA configuration" in problem or key in {f.name for f in dataclasses.fields(GAConfig)}:
        return ("ga", key) if key in {f.name for f in dataclasses.fields(GAConfig)} else None
    if key == "sequential":
        return "", "multi"
    if key in {f.name for f in dataclasses.fields(JobSpec)}:
        return "", key
    return None


def _spec_error(e: Exception, loc: _Located) -> JobFileError:
    """Turn a JobSpec validation error into one located line per problem."""
    msg = str(e)
    for prefix in (f"{loc.source}: ", "invalid job: "):
        msg = msg.removeprefix(prefix)
    lines = []
    for problem in msg.split("; "):
        key = _locate_problem(problem)
        problem = problem.removeprefix("invalid GA configuration: ")
        if key is None:
            lines.append(f"{loc.source}: {problem}")
        else:
            lines.append(f"{loc.at(*key)}: {'[ga] ' if key[0] == 'ga' else ''}{problem}")
    return JobFileError("\n".join(lines))


def _resolve(entries: list[str], base_dir: Path) -> list[str]:
    out = []
    for e in entries:
        if is_motion_path(e):
            p = Path(e).expanduser()
            out.append(str((p if p.is_absolute() else base_dir / p).resolve()))
        else:
            out.append(e)
    return out


def _nesting_problem(text: str) -> tuple[int, int] | None:
    """``(line, depth)`` where arrays / inline tables first nest deeper than :data:`MAX_NESTING` (brackets in
    strings and comments are skipped roughly: a deep file is refused, a shallow one goes to the parser).

    One function (C901 12): a character scanner whose three states (in a string, in a comment, the depth)
    change together in one loop; split, each part would have to hand them back."""
    depth, line, quote = 0, 1, ""
    comment = False
    for ch in text:
        if ch == "\n":
            line, comment = line + 1, False
            if quote in ("'", '"'):
                quote = ""
        elif comment:
            continue
        elif quote:
            if ch == quote:
                quote = ""
        elif ch in "'\"":
            quote = ch
        elif ch == "#":
            comment = True
        elif ch in "[{":
            depth += 1
            if depth > MAX_NESTING:
                return line, depth
        elif ch in "]}":
            depth = max(0, depth - 1)
    return None


def _check_values(data: dict[str, Any], loc: _Located) -> None:
    """Refuse what no job key takes, anywhere in the file: integers beyond 64 bits, lists of more than
    :data:`MAX_LIST_ENTRIES` entries, strings of more than :data:`MAX_STRING_CHARS` (NaN and infinities are
    refused by :class:`~engine.jobspec.JobSpec`'s validation, where every number's range is)."""
    for key, value in data.items():
        table_items = value.items() if isinstance(value, dict) and key in _TABLES else [(None, value)]
        for sub, v in table_items:
            table, name = (key, sub) if sub is not None else ("", key)
            stack = [v]
            while stack:
                x = stack.pop()
                problem = None
                if isinstance(x, int) and not isinstance(x, bool) and not -INT64 <= x < INT64:
                    problem = f"integer {short_repr(x, 30)} is beyond 64 bits"
                elif isinstance(x, str) and len(x) > MAX_STRING_CHARS:
                    problem = f"a string of {len(x)} characters, more than {MAX_STRING_CHARS}"
                elif isinstance(x, list):
                    if len(x) > MAX_LIST_ENTRIES:
                        problem = f"a list of {len(x)} entries, more than {MAX_LIST_ENTRIES}"
                    stack.extend(x)
                elif isinstance(x, dict):
                    stack.extend(x.values())
                if problem:
                    raise loc.error(table, name, problem)


def _parse_toml(text: str, source: str) -> dict[str, Any]:
    """The TOML tables of a job file's text, or a :class:`JobFileError` with the line (nesting deeper than
    :data:`MAX_NESTING`, malformed TOML)."""
    deep = _nesting_problem(text)
    if deep:
        raise JobFileError(f"{source}:{deep[0]}: arrays or tables nested {deep[1]} deep; a job file nests at "
                           f"most {MAX_NESTING}")
    try:
        data = tomllib.loads(text)
    except RecursionError:
        raise JobFileError(f"{source}: arrays or tables nested too deeply") from None
    except tomllib.TOMLDecodeError as e:
        msg = str(e)
        m = _AT.search(msg)
        if m and m.group(1):
            where = f"{source}:{m.group(1)}:{m.group(2)}"
        else:  # "at end of document": the last line
            where = f"{source}:{max(1, len(text.splitlines()))}" if m else source
        raise JobFileError(f"{where}: malformed TOML: {_AT.sub('', msg)}") from None
    return data


def loads(text: str, source: str = "<job>", base_dir: Path | None = None) -> JobFile:
    """Parse a job file's text; ``source`` names it in errors, motion files resolve against ``base_dir``.

    Bounds (each a one-line error with the line): nesting of at most :data:`MAX_NESTING`, 64-bit integers,
    lists of at most :data:`MAX_LIST_ENTRIES`, strings of at most :data:`MAX_STRING_CHARS`; the job's own
    ranges are :class:`~engine.jobspec.JobSpec`'s."""
    data = _parse_toml(text, source)
    loc = _Located(source, text)
    cv_keys = _pop_cv_keys(data, loc)
    _check_values(data, loc)
    _check_types(data, loc)
    keep_every = data.pop("keep_every", None)
    if keep_every is not None and not (isinstance(keep_every, int) and not isinstance(keep_every, bool)
                                       and keep_every >= 0):
        raise loc.error("", "keep_every", f"expected an integer >= 0, got {short_repr(keep_every)}")
    data.setdefault("experiment", "custom")
    base = base_dir or Path.cwd()
    for k in MOTION_KEYS:
        if k in data:
            data[k] = _resolve(data[k], base)
    try:
        spec = JobSpec.from_json(data, where=source)
    except (JobSpecError, ValueError, TypeError) as e:
        raise _spec_error(e, loc) from None
    valid = robot_names()
    for role in ("teacher", "student"):
        if getattr(spec, role) not in valid:
            raise loc.error("", role, f"unknown robot {getattr(spec, role)!r}; valid robots: "
                                      f"{', '.join(valid)} (add one with 'imitate robots add DIR')")
    cv = None
    if cv_keys is not None:
        from engine.cv import CvSpec

        try:
            cv = CvSpec(job=spec, **cv_keys)
        except JobSpecError as e:
            raise JobFileError(f"{source}: {e}") from None
    return JobFile(spec=spec, keep_every=keep_every, source=source, cv=cv, key_lines=loc.lines)


CV_FILE_KEYS: dict[str, tuple[type, ...]] = {"folds": (int,), "final": (bool,), "ridge_lambda": (int, float)}
"""Keys of a job file with ``kind = "cv"`` (a cross-validation job, engine.cv) and their TOML types."""


def _pop_cv_keys(data: dict[str, Any], loc: _Located) -> dict[str, Any] | None:
    """Take ``kind`` and the cross-validation keys out of a job file's top table; None unless kind = "cv"."""
    kind = data.pop("kind", None)
    if kind is None:
        bad = sorted(set(data) & set(CV_FILE_KEYS))
        if bad:
            raise loc.error("", bad[0], 'only a cross-validation job (kind = "cv") has this key')
        return None
    if kind != "cv":
        raise loc.error("", "kind", f'expected "cv" (a cross-validation job) or no kind, got {kind!r}')
    out: dict[str, Any] = {}
    for key, allowed in CV_FILE_KEYS.items():
        if key in data:
            v = data.pop(key)
            if not isinstance(v, allowed) or (isinstance(v, bool) and bool not in allowed):
                raise loc.error("", key, f"expected {' or '.join(t.__name__ for t in allowed)}, got {v!r}")
            out[key] = v
    return out


def load(path: str | Path) -> JobFile:
    """Read and parse a job file (``-`` reads standard input, motion files relative to the working folder)."""
    if str(path) == "-":
        import sys

        text = sys.stdin.read(MAX_JOB_FILE_BYTES + 1)
        if len(text) > MAX_JOB_FILE_BYTES:
            raise JobFileError(f"<stdin>: larger than the {MAX_JOB_FILE_BYTES // 1024} KiB a job file may "
                               "have")
        return loads(text, source="<stdin>", base_dir=Path.cwd())
    p = Path(path)
    try:
        raw = read_bounded(p, lambda message: JobFileError(f"{p}: {message}"), MAX_JOB_FILE_BYTES)
    except OSError as e:
        raise JobFileError(f"cannot read job file {p}: {e.strerror or e}") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as e:
        line = raw[: e.start].count(b"\n") + 1
        raise JobFileError(f"{p}:{line}: not UTF-8 text ({e.reason} at byte {e.start})") from None
    return loads(text, source=str(p), base_dir=p.resolve().parent)


def dumps(spec: JobSpec, keep_every: int | None = None) -> str:
    """A job file for ``spec`` (what ``imitate show JOB --toml`` could print; also used by tests)."""
    d = spec.to_json()
    ga, sim, objective = d.pop("ga"), d.pop("sim"), d.pop("objective")
    lines = [f"{k} = {_toml_value(v)}" for k, v in d.items()]
    if keep_every is not None:
        lines.append(f"keep_every = {keep_every}")
    lines += ["", "[ga]", *(f"{k} = {_toml_value(v)}" for k, v in ga.items())]
    lines += ["", "[sim]", *(f"{k} = {_toml_value(v)}" for k, v in sim.items() if v is not None)]
    lines += ["", "[objective]", *(f"{k} = {_toml_value(v)}" for k, v in objective.items())]
    return "\n".join(lines) + "\n"


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int | float):
        return repr(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {v!r} as TOML")
