"""The retarget cache is verified, not trusted on its key: a cache file with an intact
``meta.cache_key`` but other content is computed again (said once), a cache folder replaced by a file is
skipped without a traceback, and no mutant of a cache file is ever used as the motion (hypothesis, seeded).

Real retargeting (HOAP-2, which needs no added robot), real files in a temporary data folder.
"""

from __future__ import annotations

import copy
import json
import logging
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import robots
from motions import retarget_cache

NAME, ROBOT = "bow", "hoap2"



def _cached(data_dir: Path) -> tuple[Path, dict[str, Any], np.ndarray]:
    """Retarget once; the cache file, its JSON and the angles it holds (rad, ``(frames, joints)``)."""
    m = retarget_cache.retargeted(NAME, ROBOT)
    (path,) = retarget_cache.cache_dir().iterdir()
    retarget_cache._MEMORY.clear()
    return path, json.loads(path.read_text(encoding="utf-8")), m.angles_rad.copy()


def _three_frames(d: dict[str, Any]) -> None:
    d["angles_rad"] = d["angles_rad"][:3]


def _reversed_names(d: dict[str, Any]) -> None:
    d["joint_names"] = d["joint_names"][::-1]


def _five_joints(d: dict[str, Any]) -> None:
    d["joint_names"] = d["joint_names"][:5]
    d["angles_rad"] = [row[:5] for row in d["angles_rad"]]


def _hundred_rad(d: dict[str, Any]) -> None:
    d["angles_rad"] = [[100.0] * len(row) for row in d["angles_rad"]]


def _no_hash(d: dict[str, Any]) -> None:
    del d["meta"]["content_sha256"]


def _one_angle(d: dict[str, Any]) -> None:
    d["angles_rad"][7][2] += 1e-3


@pytest.mark.parametrize("alter", [_three_frames, _reversed_names, _five_joints, _hundred_rad, _no_hash,
                                   _one_angle], ids=lambda f: f.__name__.strip("_"))
def test_an_altered_cache_file_with_its_key_intact_is_computed_again_and_said_once(
        data_dir: Path, alter: Callable[[dict[str, Any]], None], caplog: pytest.LogCaptureFixture) -> None:
    path, doc, angles = _cached(data_dir)
    again = retarget_cache.retargeted(NAME, ROBOT)
    assert doc["meta"]["content_sha256"] == retarget_cache.content_digest(again)
    retarget_cache._MEMORY.clear()
    bad = copy.deepcopy(doc)
    alter(bad)
    assert bad["meta"]["cache_key"] == doc["meta"]["cache_key"]
    path.write_text(json.dumps(bad), encoding="utf-8")
    with caplog.at_level(logging.WARNING, logger="imitate.cache"):
        m = retarget_cache.retargeted(NAME, ROBOT)
        retarget_cache._MEMORY.clear()
        path.write_text(json.dumps(bad), encoding="utf-8")
        again = retarget_cache.retargeted(NAME, ROBOT)  # the same file spoiled again: not said twice
    assert np.array_equal(m.angles_rad, angles) and np.array_equal(again.angles_rad, angles)
    said = [r.getMessage() for r in caplog.records if r.name == "imitate.cache"]
    assert len(said) == 1 and str(path) in said[0] and "computing it again" in said[0], said
    assert json.loads(path.read_text(encoding="utf-8")) == doc  # rewritten with the right content


def test_a_rehashed_file_of_another_shape_rate_order_or_range_is_refused_after_the_hash(
        data_dir: Path, caplog: pytest.LogCaptureFixture) -> None:
    """Past a consistent content hash (one written for the altered content), the file must still be the
    requested motion: the source's frames and rate, the robot's joints in the model's order, angles in
    range."""
    from motions.formats import read_json

    path, doc, _ = _cached(data_dir)
    key = doc["meta"]["cache_key"]
    cases: list[tuple[Callable[[dict[str, Any]], None], str]] = [
        (_three_frames, "3 frames at"), (lambda d: d.update(rate_hz=8.0), "at 8 Hz, the source has"),
        (_reversed_names, "model's order"), (_hundred_rad, "outside its range"),
        (lambda d: d.update(name="kick_left"), "it is kick_left.hoap2, not bow.hoap2")]
    for change, why in cases:
        bad = copy.deepcopy(doc)
        change(bad)
        path.write_text(json.dumps(bad), encoding="utf-8")
        bad["meta"]["content_sha256"] = retarget_cache.content_digest(read_json(path))
        path.write_text(json.dumps(bad), encoding="utf-8")
        retarget_cache._WARNED.clear()
        caplog.clear()
        with caplog.at_level(logging.WARNING, logger="imitate.cache"):
            assert retarget_cache._read(path, key, NAME, ROBOT) is None
        said = [r.getMessage() for r in caplog.records if r.name == "imitate.cache"]
        assert len(said) == 1 and why in said[0], (why, said)


def test_a_cache_folder_replaced_by_a_file_is_skipped_without_a_traceback(
        data_dir: Path, caplog: pytest.LogCaptureFixture) -> None:
    retarget_cache.cache_dir().parent.mkdir(parents=True)
    retarget_cache.cache_dir().write_text("not a folder", encoding="utf-8")
    with caplog.at_level(logging.WARNING, logger="imitate.cache"):
        m = retarget_cache.retargeted(NAME, ROBOT)
        retarget_cache._MEMORY.clear()
        again = retarget_cache.retargeted(NAME, ROBOT)
    assert np.array_equal(m.angles_rad, again.angles_rad) and m.frames > 0
    said = [r.getMessage() for r in caplog.records if r.name == "imitate.cache"]
    assert len(said) == 1 and "not written" in said[0] and str(retarget_cache.cache_dir()) in said[0], said
    assert retarget_cache.cache_dir().read_text(encoding="utf-8") == "not a folder"  # left as it was


# ---------------------------------------------------------------------------------------------- hypothesis
CACHE_FUZZ = settings(max_examples=150, deadline=None, derandomize=True, database=None,
                      suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
"""150 seeded mutants of one cache file, no deadline (a shared 2-core machine), no example database."""

_VALUES = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-10**6, 10**6),
                    st.text(max_size=5), st.none(), st.booleans(), st.just([]), st.just({}))


@st.composite
def _mutation(draw: st.DrawFn) -> tuple[str, Any]:
    """A path into the cache file's JSON and a value to put there (or ``"del"`` / ``"text"`` cuts)."""
    kind = draw(st.sampled_from(["angle", "name", "meta", "top", "cut", "drop_row"]))
    if kind == "angle":
        return kind, (draw(st.integers(0, 200)), draw(st.integers(0, 30)),
                      draw(st.one_of(st.floats(-1e3, 1e3), st.floats(allow_nan=True), _VALUES)))
    if kind == "name":
        return kind, (draw(st.integers(0, 30)), draw(st.one_of(st.sampled_from(
            robots.load(ROBOT).joint_names), _VALUES)))
    if kind == "meta":
        return kind, (draw(st.sampled_from(["cache_key", "content_sha256", "retargeted_from", "x"])),
                      draw(_VALUES))
    if kind == "top":
        return kind, (draw(st.sampled_from(["robot", "rate_hz", "name", "version", "format", "role"])),
                      draw(_VALUES))
    if kind == "cut":
        return kind, draw(st.floats(0.0, 1.0))
    return kind, draw(st.integers(0, 200))


def _apply(doc: dict[str, Any], text: str, mutation: tuple[str, Any]) -> str:
    kind, arg = mutation
    d = copy.deepcopy(doc)
    if kind == "cut":
        return text[: int(len(text) * arg)]
    if kind == "angle":
        f, j, v = arg
        d["angles_rad"][f % len(d["angles_rad"])][j % len(d["joint_names"])] = v
    elif kind == "name":
        i, v = arg
        d["joint_names"][i % len(d["joint_names"])] = v
    elif kind == "meta":
        d["meta"][arg[0]] = arg[1]
    elif kind == "top":
        d[arg[0]] = arg[1]
    else:
        d["angles_rad"].pop(arg % len(d["angles_rad"]))
    return json.dumps(d)


@CACHE_FUZZ
@given(mutations=st.lists(_mutation(), min_size=1, max_size=3))
def test_no_mutant_of_a_cache_file_is_used_unless_it_is_the_motion(
        data_dir: Path, mutations: list[tuple[str, Any]]) -> None:
    """Every mutant is either refused (None: computed again by the caller) or read as exactly the motion
    the file held: never another one, never an exception."""
    if not retarget_cache.cache_dir().is_dir() or not any(retarget_cache.cache_dir().iterdir()):
        _cached(data_dir)
    (path,) = [p for p in retarget_cache.cache_dir().iterdir() if p.suffix == ".json"]
    good_text = path.read_text(encoding="utf-8")
    doc = json.loads(good_text)
    want = np.array(doc["angles_rad"])
    text = good_text
    for m in mutations:
        text = _apply(json.loads(text) if _parses(text) else doc, text, m)
    path.write_text(text, encoding="utf-8")
    try:
        got = retarget_cache._read(path, doc["meta"]["cache_key"], NAME, ROBOT)
    finally:
        path.write_text(good_text, encoding="utf-8")
    if got is not None:
        assert list(got.joint_names) == doc["joint_names"] and np.array_equal(got.angles_rad, want)
        assert got.robot == ROBOT and got.rate_hz == doc["rate_hz"]


def _parses(text: str) -> bool:
    try:
        d = json.loads(text)
    except ValueError:
        return False
    return (isinstance(d, dict) and isinstance(d.get("angles_rad"), list) and bool(d["angles_rad"])
            and all(isinstance(r, list) for r in d["angles_rad"]) and isinstance(d.get("joint_names"), list)
            and bool(d["joint_names"]) and isinstance(d.get("meta"), dict))
