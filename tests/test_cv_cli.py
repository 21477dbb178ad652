"""``imitate cv`` as a user meets it: a job label full of markup is shown as typed (progress bar, report),
a bad ``--out`` fails before anything runs, an unknown motion in a job file names the file and the line; and
no CLI module builds its own rich Console or progress column (cli/common.py's helpers turn markup off)."""

from __future__ import annotations

import ast
import json
import subprocess
import sys
from pathlib import Path

from motions import corpus
from tests.test_cv import SMALL
from tests.test_damaged_db import run_cli

ROOT = Path(__file__).resolve().parent.parent
LABEL = "x[/]y {task} [bold]z"
"""A closing tag with nothing open (a MarkupError when parsed), a format field, a tag that would vanish."""


def _job(tmp_path: Path, label: str = LABEL, train: tuple[str, ...] = SMALL) -> Path:
    text = ('kind = "cv"\nfolds = 0\nfinal = false\nmethod = "similarity"\ngenerations = 2\n'
            f'label = {json.dumps(label)}\n'
            f'train = {json.dumps(list(train))}\ntest = []\n'
            f'teacher_joints = {json.dumps(list(corpus.joints("hoap2")))}\n'
            f'student_joints = {json.dumps(list(corpus.joints("khr2hv")))}\n'
            '[ga]\npopulation = 6\n')
    path = tmp_path / "job.toml"
    path.write_text(text, encoding="utf-8")
    return path


def test_cv_shows_a_label_full_of_markup_as_typed(tmp_path: Path) -> None:
    job = _job(tmp_path)
    r = subprocess.run([sys.executable, "-m", "cli", "cv", str(job), "--db", str(tmp_path / "c.db")],
                       capture_output=True, text=True, timeout=600, cwd=ROOT)
    assert r.returncode == 0, r.stderr[-3000:]
    assert "Traceback" not in r.stderr and "MarkupError" not in r.stderr
    assert f"custom/{LABEL} #1" in r.stderr, r.stderr[-2000:]  # the progress bar's title, literally
    assert "cross-validation hoap2 -> khr2hv, job 1" in r.stdout and "turn_left" in r.stdout, r.stdout


def test_cv_final_checks_its_output_folder_before_running(tmp_path: Path) -> None:
    db = tmp_path / "c.db"
    code, _, err = run_cli("cv", str(_job(tmp_path)), "--final", "--out", "/proc/x", "--db", str(db))
    assert code == 2 and "--out /proc/x: cannot write the final matrix there" in err, err
    assert "nothing was run" in err and not db.exists()  # no job was even stored


def test_cv_with_an_unknown_train_motion_names_the_file_and_line(tmp_path: Path) -> None:
    job = _job(tmp_path, train=("turn_left", "no_such_motion"))
    line = job.read_text(encoding="utf-8").splitlines().index(
        'train = ["turn_left", "no_such_motion"]') + 1
    code, _, err = run_cli("cv", str(job), "--db", str(tmp_path / "c.db"))
    assert code == 2 and f"{job}:{line}: train: " in err and "no_such_motion" in err, err
    code, _, err_submit = run_cli("submit", str(job), "--db", str(tmp_path / "q.db"))
    assert code == 2 and f"{job}:{line}: train: " in err_submit, err_submit  # as submit says it


def test_no_cli_module_builds_its_own_console_or_progress_column() -> None:
    """Text reaches rich only through cli/common.py's rich_console (markup off) and progress_bar (literal
    task fields): a new ``Console(...)`` or ``TextColumn(...)`` elsewhere in cli/ would parse user text as
    markup again."""
    found = []
    for path in sorted((ROOT / "cli").glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if not isinstance(node, ast.Call):
                continue
            f = node.func
            name = f.attr if isinstance(f, ast.Attribute) else getattr(f, "id", None)
            if name not in ("Console", "TextColumn", "Progress"):
                continue
            off = any(k.arg == "markup" and isinstance(k.value, ast.Constant) and k.value.value is False
                      for k in node.keywords)
            if path.name != "common.py" or (name != "Progress" and not off):
                found.append(f"{path.name}:{node.lineno}: {name}(...)")
    assert not found, found


def test_the_cli_console_prints_markup_and_format_fields_as_typed() -> None:
    import io

    from cli.common import progress_bar, rich_console

    c = rich_console()
    c.file = io.StringIO()
    c.print(LABEL)
    with progress_bar(c) as p:
        p.add_task("t", total=1, title=LABEL, status="[/]")
    out = c.file.getvalue()
    assert out.splitlines()[0] == LABEL and LABEL in out and "[/]" in out.splitlines()[-1], out
