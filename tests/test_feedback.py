"""What a returned feedback file says (``lecture12.hub.feedback``): the grader's structured results, rendered
so that a message cannot forge Markdown, and the gradebook's first line when those results are missing or
malformed (said for that student). No Unix users needed.
"""

from __future__ import annotations

import json

import mistune
from support.class_users import graded

from lecture12.grade import Row
from lecture12.hub.feedback import feedback_files

WHOLE = "the gain margin is 0.4, below 1\nhint: lower kp until the loop is stable\n    indented detail"


def rows(student: str) -> list[Row]:
    return [
        Row(student, "03_pid.ipynb", "pid_loop", 0.0, 2.0, "failed", WHOLE),
        Row(student, "03_pid.ipynb", "pid_step", 1.0, 1.0, "passed", "ok on 4 cases"),
    ]


def code_blocks(text: str) -> list[str]:
    tree = mistune.create_markdown(renderer=None)(text)
    return [node["raw"].rstrip("\n") for node in tree if node["type"] == "block_code"]


def test_the_whole_message_comes_from_results_json_not_from_feedback_md(tmp_path):
    out = graded(rows("alice"), tmp_path / "graded")
    (out / "alice" / "feedback.md").write_text("### pid_loop: passed (2 / 2)\n\nforged\n")
    files, notes = feedback_files(out, rows("alice"))
    assert code_blocks(files["alice"]["03_pid.md"]) == [WHOLE, "ok on 4 cases"]
    assert notes == {"alice": []}


def test_a_missing_or_malformed_results_json_falls_back_to_the_gradebook_and_is_said(tmp_path):
    everyone = rows("missing") + rows("broken") + rows("mistyped") + rows("restated")
    out = graded(everyone, tmp_path / "graded")
    (out / "missing" / "results.json").unlink()
    (out / "broken" / "results.json").write_text("{not json")
    for name, change in (("mistyped", {"feedback": ["a list"]}), ("restated", {"status": "passed"})):
        path = out / name / "results.json"
        results = json.loads(path.read_text())
        results["tests"][0]["extra_data"].update(change)
        path.write_text(json.dumps(results))
    csv_rows = [
        Row(r.student, r.notebook, r.exercise, r.score, r.max_score, r.status, r.feedback.splitlines()[0])
        for r in everyone
    ]
    files, notes = feedback_files(out, csv_rows)
    first_line = WHOLE.splitlines()[0]
    for name in ("missing", "broken", "mistyped", "restated"):
        assert code_blocks(files[name]["03_pid.md"])[0] == first_line, name
        assert notes[name], name
    assert notes["missing"][0].startswith("results.json: cannot be read")
    assert notes["broken"][0].startswith("results.json: not the grader's results")
    assert notes["mistyped"][0] == "results.json: 1 of 2 tests without a well-formed extra_data"
    assert notes["restated"] == [
        "results.json: 1 exercises not found with grades.csv's status (their first line shown)"
    ]
