"""Fuzzing every file reader (RCB, HOAP-2 CSV, our JSON / CSV / NPZ motions, job TOML) with hypothesis.

Inputs are mutants of valid files: Kondo's real RCB shipped in ``motions/library/sources`` and files these
tests write. For every mutant the reader either

- refuses it with *one line* that names the file (and, where the format has lines, the line), as one of the
  errors a user is meant to see (a ``ValueError``: ``MotionError``, ``RcbFormatError``, ``JobFileError``),
  never another exception (``RecursionError``, ``OverflowError``, ``IndexError``, ``TypeError`` ...), or
- accepts it, and then the value satisfies every invariant of a valid file (bounds, finite numbers, joint
  names of the robot, a byte-identical round trip where the format promises one).

``submit`` of a mutated job file queues a job only when it is accepted; after an error nothing is queued.

The suite is seeded (``derandomize``): the same examples run every time, in CI as here.
"""

from __future__ import annotations

import io
import json
import re
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import robots
from engine import jobtoml
from motions import formats
from motions.hoap2_csv import read_hoap2_csv, write_hoap2_csv
from motions.io import find_motion, load_motion
from motions.limits import MAX_DURATION_S, MAX_FRAMES, MAX_RATE_HZ, MIN_RATE_HZ
from motions.motion import Motion
from motions.rcb import RcbFile, RcbHeader, RcbLink, format_rcb, load_trajectory, parse_rcb, read_rcb
from motions.rcb.format import chain_links
from tests.conftest import ARM_S, ARM_T, synthetic_source

ROOT = Path(__file__).resolve().parent.parent
KONDO_KICK = ROOT / "motions" / "library" / "sources" / "2HV013RC_Kick_Right.RCB"

FUZZ = settings(max_examples=200, deadline=None, derandomize=True, database=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
"""Each reader: 200 seeded examples, no deadline (a shared 2-core machine), no example database."""

# Tokens a crafted file uses: full-width and other non-ASCII digits, huge and non-finite numbers, nesting,
# separators, control characters, markup.
TOKENS: tuple[str, ...] = (
    "３０", "٣", "1_0", "+5", "-1", "0", "007", "-0", "9" * 400, "1e999", "-1e999", "1e-300", "1e300", "NaN",
    "nan", "inf", "-inf", "Infinity", "0.001", "1000000", "[", "]", "{", "}", "[" * 200, "]" * 200, ",", "=",
    ":", '"', "'", "#", "\r", "\n", "\r\n", "\t", " ", "\x00", "\x1b[31m", "[/]", "R", "[Item0]", "[Link0]",
    "true", "null", "\ufeff", "é", "\u2028",
)

NUMBER_TOKENS: tuple[str, ...] = (
    "３０", "１", "٣", "1_0", "+5", "-1", "007", "-0", "9" * 400, "1" + "0" * 30, "1e999", "1e-300", "1e300",
    "NaN", "inf", "0.001", "1000000", "", " 1", "0x10",
)
"""What a mutation puts in place of a number: other spellings, non-ASCII digits, huge and non-finite
values."""


@pytest.fixture(scope="module")
def work() -> Iterator[Path]:
    """A folder for the mutants (module-scoped: hypothesis runs many examples in one test call)."""
    with tempfile.TemporaryDirectory(prefix="imitate-fuzz-") as d:
        yield Path(d)


# ---------------------------------------------------------------------------------------------- mutation
@st.composite
def mutated_text(draw: st.DrawFn, text: str) -> str:
    """``text`` with 1-4 edits: a token inserted or put in place of a span, a span deleted, a line
    duplicated, deleted or swapped, a number replaced."""
    for _ in range(draw(st.integers(1, 4))):
        lines = text.split("\n")
        kind = draw(st.sampled_from(["insert", "replace", "delete", "dup", "drop", "swap", "number",
                                     "number"]))
        if kind in ("dup", "drop", "swap") and len(lines) > 1:
            i = draw(st.integers(0, len(lines) - 1))
            j = draw(st.integers(0, len(lines) - 1))
            if kind == "dup":
                lines.insert(j, lines[i])
            elif kind == "drop":
                del lines[i]
            else:
                lines[i], lines[j] = lines[j], lines[i]
            text = "\n".join(lines)
            continue
        if kind == "number":
            spans = [m.span() for m in re.finditer(r"-?[0-9][0-9.eE+-]*", text)]
            if spans:
                a, b = draw(st.sampled_from(spans))
                text = text[:a] + draw(st.sampled_from(NUMBER_TOKENS)) + text[b:]
                continue
        i = draw(st.integers(0, len(text)))
        j = min(len(text), i + draw(st.integers(0, 12)))
        token = draw(st.sampled_from(TOKENS) | st.text(max_size=4))
        text = (text[:i] + token + text[i:] if kind == "insert" else
                text[:i] + token + text[j:] if kind == "replace" else text[:i] + text[j:])
    return text


def mutated_bytes(data: bytes) -> st.SearchStrategy[bytes]:
    """Bytes of ``data`` with a few bytes flipped, deleted or inserted, or truncated."""

    @st.composite
    def build(draw: st.DrawFn) -> bytes:
        out = bytearray(data)
        for _ in range(draw(st.integers(1, 4))):
            kind = draw(st.sampled_from(["flip", "delete", "insert", "truncate"]))
            i = draw(st.integers(0, max(0, len(out) - 1)))
            if kind == "flip" and out:
                out[i] ^= 1 << draw(st.integers(0, 7))
            elif kind == "delete":
                del out[i: i + draw(st.integers(1, 16))]
            elif kind == "insert":
                out[i:i] = draw(st.binary(min_size=1, max_size=8))
            else:
                del out[i:]
        return bytes(out)

    return build()


# ---------------------------------------------------------------------------------------------- the oracle
def refused_cleanly(err: BaseException, path: Path, lines: bool) -> None:
    """The error a user may see for a malformed ``path``: a ValueError on one line that names the file (and,
    for line-based formats, a line number right after it, unless the problem is the whole file)."""
    assert isinstance(err, ValueError), f"{type(err).__name__} escaped the reader: {err!r}"
    text = str(err.args[0]) if isinstance(err, KeyError) and err.args else str(err)
    assert "\n" not in text and "\r" not in text, f"a multi-line error: {text!r}"
    assert str(path) in text, f"the error does not name the file: {text!r}"
    if lines:
        after = text.split(str(path), 1)[1]
        whole_file = ("no motion rows", "empty file", "larger than", "missing key", "no header row",
                      "missing header", "nothing to play", "plays ", "rate_hz", "frames", "is a khr2hv",
                      "holds a")
        assert re.match(r"(:|, line )[0-9]+", after) or any(w in after for w in whole_file), \
            f"the error names no line: {text!r}"


def read_or_refuse(reader: Callable[[Path], Any], path: Path, lines: bool) -> Any:
    """``reader(path)``, or ``None`` after checking that the refusal is clean."""
    try:
        return reader(path)
    except Exception as e:  # the oracle decides what is allowed
        refused_cleanly(e, path, lines)
        return None


def mutant_motion(reader: Callable[[Path], Motion], path: Path, text: str) -> Motion | None:
    """Write the mutant ``text`` to ``path`` and read it: ``None`` after a clean refusal, else the motion,
    checked by :func:`valid_motion`."""
    path.write_bytes(text.encode("utf-8", "surrogatepass"))
    motion = read_or_refuse(reader, path, lines=True)
    if motion is not None:
        valid_motion(motion)
    return motion


def valid_motion(m: Motion) -> None:
    """Every invariant of a motion read from a valid file."""
    spec = robots.load(m.robot)
    assert m.robot in robots.ROBOT_NAMES and set(m.joint_names) <= set(spec.joint_names)
    assert len(set(m.joint_names)) == len(m.joint_names)
    assert MIN_RATE_HZ <= m.rate_hz <= MAX_RATE_HZ and 1 <= m.frames <= MAX_FRAMES
    assert m.duration_s <= MAX_DURATION_S
    assert m.angles_rad.dtype == np.float64 and np.isfinite(m.angles_rad).all()
    json.dumps(m.meta, allow_nan=False)  # meta is plain, finite JSON


def _same(a: Motion, b: Motion) -> None:
    assert (a.robot, a.joint_names, a.rate_hz, a.name, a.role, a.provenance) == \
        (b.robot, b.joint_names, b.rate_hz, b.name, b.role, b.provenance)
    assert np.array_equal(a.angles_rad, b.angles_rad) and a.meta == b.meta


# ---------------------------------------------------------------------------------------------- RCB
def _kondo_rcb() -> bytes:
    return KONDO_KICK.read_bytes()


def _written_rcb() -> bytes:
    """An RCB file imitate writes from scratch (canonical layout): three poses of the kick's first items and a
    branch link, as a scenario-free motion."""
    kondo = parse_rcb(_kondo_rcb())
    items = kondo.items[:3]
    links = (*chain_links(3), RcbLink(origin=2, final=0, main=1, point=(10, 20)))
    return format_rcb(RcbFile(RcbHeader(name="written"), items, links))


def _rcb_mutants(seed: bytes) -> st.SearchStrategy[bytes]:
    return st.one_of(mutated_bytes(seed),
                     mutated_text(seed.decode("cp932")).map(lambda t: t.encode("cp932", "replace")))


@FUZZ
@given(data=st.one_of(_rcb_mutants(_kondo_rcb()), _rcb_mutants(_written_rcb())))
def test_rcb_mutants_are_refused_in_one_line_or_valid(work: Path, data: bytes) -> None:
    path = work / "mutant.RCB"
    path.write_bytes(data)
    rcb = read_or_refuse(read_rcb, path, lines=True)
    if rcb is None:
        return
    assert format_rcb(rcb) == data  # the parser keeps what it accepted, byte for byte
    assert all(0 <= it.speed <= 255 and all(0 <= v <= 65535 for v in it.channels) for it in rcb.items)
    assert all(0 <= ln.origin < len(rcb.items) and 0 <= ln.final < len(rcb.items) for ln in rcb.links)
    assert not rcb.items or 0 <= rcb.header.start < len(rcb.items)
    numeric = re.findall(rb"^(?:Type|Width|Height|Items|Links|Start|Port|Ctrl|Left|Top|Color|Prm|Main|Origin|"
                         rb"Final|Point)=(.*?)\r?$", data, flags=re.M)
    assert all(re.fullmatch(rb"[0-9+,-]*", v) for v in numeric), "a number that is not ASCII digits"
    motion = read_or_refuse(load_trajectory, path, lines=False)
    if motion is not None:
        valid_motion(motion)


# ---------------------------------------------------------------------------------------------- HOAP-2 CSV
def _hoap2_csv_text() -> str:
    kick = find_motion("kick")
    short = kick.with_(rate_hz=1000.0, angles_rad=kick.angles_rad[:25])
    buf = Path(tempfile.mkdtemp(prefix="imitate-fuzz-")) / "seed.csv"
    write_hoap2_csv(short, buf)
    return buf.read_text()


HOAP2_CSV = _hoap2_csv_text()


@FUZZ
@given(text=mutated_text(HOAP2_CSV))
def test_hoap2_csv_mutants_are_refused_in_one_line_or_valid(work: Path, text: str) -> None:
    motion = mutant_motion(read_hoap2_csv, work / "mutant.csv", text)
    if motion is None:
        return
    spec = robots.load("hoap2")
    motion.validate(spec)  # within the joint limits (the reader checks them)
    assert motion.rate_hz == 1000.0 / motion.meta["sampling_period_ms"]


# ---------------------------------------------------------------------------------------------- our formats
def _probe() -> Motion:
    m = synthetic_source("a", "hoap2")
    return m.with_(angles_rad=m.angles_rad[:12], role="train", provenance="fuzz seed", meta={"k": [1, 2.5]})


PROBE = _probe()


@FUZZ
@given(text=mutated_text(formats.motion_to_json(PROBE)))
def test_json_motion_mutants_are_refused_in_one_line_or_valid(work: Path, text: str) -> None:
    motion = mutant_motion(formats.read_json, work / "mutant.json", text)
    if motion is None:
        return
    again = work / "again.json"
    formats.write_json(motion, again)
    _same(formats.read_json(again), motion)  # what was accepted writes back and reads back the same


JSON_VALUES = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=8)
    | st.sampled_from([10**400, -(10**30), 1e300, 1e-300, 0.001, float("nan"), float("inf")]),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=4), inner, max_size=3),
    max_leaves=12,
)


@FUZZ
@given(key=st.sampled_from(["format", "version", "robot", "joint_names", "rate_hz", "angles_rad", "name",
                            "role", "provenance", "meta", "extra"]), value=JSON_VALUES)
def test_json_motion_fields_of_any_value_are_refused_in_one_line_or_valid(work: Path, key: str,
                                                                          value: Any) -> None:
    doc = json.loads(formats.motion_to_json(PROBE))
    doc[key] = value
    path = work / "field.json"
    path.write_text(json.dumps(doc))  # NaN and Infinity written as JSON's non-standard tokens
    motion = read_or_refuse(formats.read_json, path, lines=True)
    if motion is not None:
        valid_motion(motion)


@FUZZ
@given(text=mutated_text(formats.motion_to_csv(PROBE)))
def test_csv_motion_mutants_are_refused_in_one_line_or_valid(work: Path, text: str) -> None:
    mutant_motion(formats.read_csv, work / "mutant.csv", text)


def _npz(**arrays: Any) -> bytes:
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    return buf.getvalue()


NPZ_SEED = dict(angles_rad=np.asarray(PROBE.angles_rad), joint_names=np.array(PROBE.joint_names),
                header=np.array(json.dumps({"format": "imitate-motion", "version": 1, "robot": "hoap2",
                                            "rate_hz": 16.0, "name": "a", "role": "", "provenance": "",
                                            "meta": {}})))
ARRAYS = st.sampled_from([
    np.zeros((0, 4)), np.zeros((3, 4), dtype=np.int64), np.zeros((3, 4), dtype=complex),
    np.full((3, 4), np.nan),
    np.zeros((3,)), np.zeros((3, 4, 1)), np.array(["x"]), np.array("text"), np.array(1e300),
    np.array(["larm_joint_1", "larm_joint_1", "rarm_joint_1", "rarm_joint_2"]),
    np.array([{"pickled": 1}], dtype=object), np.zeros((MAX_FRAMES + 1, 1), dtype=np.float32),
]) | st.text(max_size=40).map(np.array) | JSON_VALUES.map(lambda v: np.array(json.dumps(v)))


@FUZZ
@given(data=st.one_of(
    mutated_bytes(_npz(**NPZ_SEED)),
    st.tuples(st.sampled_from(sorted(NPZ_SEED)), ARRAYS).map(lambda kv: _npz(**{**NPZ_SEED, kv[0]: kv[1]})),
))
def test_npz_motion_mutants_are_refused_in_one_line_or_valid(work: Path, data: bytes) -> None:
    path = work / "mutant.npz"
    path.write_bytes(data)
    motion = read_or_refuse(formats.read_npz, path, lines=False)
    if motion is not None:
        valid_motion(motion)


# ---------------------------------------------------------------------------------------------- job files
@pytest.fixture(scope="module")
def job_env(work: Path) -> Path:
    """Motion files a job can name (synthetic arm motions and their ideals), in ``work/motions``."""
    d = work / "motions"
    d.mkdir(exist_ok=True)
    for name in "ab":
        for robot in ("hoap2", "khr2hv"):
            formats.write_json(synthetic_source(name, robot), d / f"{name}.{robot}.json")
    return d


JOB = "\n".join([
    'label = "fuzz"', 'method = "similarity"', 'train = ["motions/a.hoap2.json"]',
    'test = ["motions/b.hoap2.json"]',
    f"teacher_joints = {json.dumps(list(ARM_T))}", f"student_joints = {json.dumps(list(ARM_S))}",
    "generations = 5", "seed = 3", "keep_every = 2", "", "[ga]", "population = 8", "mutation_rate = 0.1", "",
    "[sim]", "timestep_s = 0.005", "",
])


@FUZZ
@given(text=mutated_text(JOB))
def test_job_file_mutants_are_refused_in_one_line_or_valid(work: Path, job_env: Path, text: str) -> None:
    path = work / "job.toml"
    path.write_bytes(text.encode("utf-8", "surrogatepass"))
    try:
        job = jobtoml.load(path)
    except Exception as e:
        refused_cleanly(e, path, lines=False)
        assert re.match(rf"{re.escape(str(path))}(:[0-9]+)*: ", str(e)), f"no file:line prefix: {e}"
        return
    from engine.jobspec import JobSpec

    assert JobSpec.loads(job.spec.dumps()) == job.spec  # a valid job: it round-trips through the store's form
    values = [job.spec.ga.population, job.spec.ga.mutation_rate, job.spec.generations, job.spec.seed]
    assert all(np.isfinite(float(v)) for v in values)


def _n_jobs(db: Path) -> int:
    from db import Store

    if not db.exists():
        return 0
    with Store(db, readonly=True) as s:
        return len(s.jobs())


@settings(FUZZ, max_examples=60, suppress_health_check=[*FUZZ.suppress_health_check,
                                                    HealthCheck.function_scoped_fixture])
@given(text=mutated_text(JOB))
def test_submit_of_a_mutated_job_queues_it_only_if_valid(work: Path, job_env: Path, text: str,
                                                        monkeypatch: pytest.MonkeyPatch,
                                                        capsys: pytest.CaptureFixture[str]) -> None:
    from cli import main

    db = work / "queue.db"
    monkeypatch.setenv("IMITATE_DB", str(db))
    monkeypatch.delenv("IMITATE_HOST", raising=False)
    path = work / "submit.toml"
    path.write_bytes(text.encode("utf-8", "surrogatepass"))
    before = _n_jobs(db)
    capsys.readouterr()
    code = main(["submit", str(path)])
    err = capsys.readouterr().err
    if code == 0:
        assert _n_jobs(db) == before + 1
        return
    assert code == 2 and _n_jobs(db) == before, "a job was queued although submit failed"
    assert err.startswith(f"imitate: error: {path}") and err.count("\n") == 1, err
    assert "Traceback" not in err


def test_fuzz_helpers_see_the_seeds_as_valid(work: Path, job_env: Path) -> None:
    """The unmutated seeds pass the oracle (so a refusal above is the mutation's doing)."""
    for name, data in (("seed.RCB", _kondo_rcb()), ("written.RCB", _written_rcb()),
                       ("seed.csv", HOAP2_CSV.encode()),
                       ("seed.json", formats.motion_to_json(PROBE).encode()), ("seed.npz", _npz(**NPZ_SEED))):
        (work / name).write_bytes(data)
        valid_motion(load_motion(work / name))
    (work / "seed.toml").write_text(JOB)
    assert jobtoml.load(work / "seed.toml").spec.generations == 5
