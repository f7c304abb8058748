"""The lecture12 command."""

import re
import subprocess
import sys

import pytest

from lecture12 import cli, lab
from lecture12.environment import NO_DELAY_SERVER_OPTION


def test_help_explains_every_subcommand(capsys):
    with pytest.raises(SystemExit) as exit_info:
        cli.main(["--help"])
    assert exit_info.value.code == 0
    out = capsys.readouterr().out
    for command in ("lab", "slides", "student"):
        assert command in out


def test_no_arguments_prints_help(capsys):
    assert cli.main([]) == 0
    assert "usage: lecture12" in capsys.readouterr().out


def test_lab_starts_jupyterlab_quietly_on_chapter_0():
    command = lab.jupyter_command(cli.NOTEBOOKS, no_browser=True, ip="127.0.0.1", port=8899)
    assert command[:3] == [sys.executable, "-m", "jupyterlab"]
    assert f"--ServerApp.root_dir={cli.NOTEBOOKS}" in command
    assert "--no-browser" in command and "--port=8899" in command and "--ip=127.0.0.1" in command
    assert NO_DELAY_SERVER_OPTION in command  # the kernel websocket without Nagle's delay (lecture12.wire)
    assert "--ServerApp.log_level=WARN" in command  # the URL lecture12 lab prints is the last line
    assert command[-1] == str(cli.NOTEBOOKS / "00_you_know_the_physics.ipynb")


@pytest.mark.parametrize(("uid", "allowed"), [(0, True), (1000, False)])
def test_lab_runs_as_root_only_with_allow_root(monkeypatch, uid, allowed):
    monkeypatch.setattr(lab.os, "geteuid", lambda: uid)
    command = lab.jupyter_command(cli.NOTEBOOKS, no_browser=False, ip="127.0.0.1", port=None)
    assert ("--allow-root" in command) is allowed


@pytest.mark.parametrize("command", ["lab", "slides", "student", "grade", "review"])
def test_each_course_command_has_a_description_and_an_example(capsys, command):
    with pytest.raises(SystemExit):
        cli.main([command, "--help"])
    out = capsys.readouterr().out
    description = out.split("\n\n", 1)[1].split("\npositional arguments:")[0].split("\noptions:")[0]
    assert len(description.split()) >= 25, description
    assert f"\n  lecture12 {command} " in out or f"\n  lecture12 {command}\n" in out  # an example
    if command == "grade":
        assert "lecture12 report" in out and "--seed" in description + out and "grades.csv" in description
        assert "lecture12 review" in out
    if command == "review":
        assert "reviewed.json" in description and "token" in description and "lecture12 report" in out


def test_notebooks_is_accepted_after_the_command(tmp_path):
    assert cli.main(["student", str(tmp_path / "out"), "--notebooks", str(cli.NOTEBOOKS)]) == 0
    assert sorted(p.name for p in (tmp_path / "out").glob("*.ipynb")) == sorted(
        p.name for p in cli.NOTEBOOKS.glob("[0-9][0-9]_*.ipynb")
    )
    with pytest.raises(SystemExit, match="does not exist"):
        cli.main(["lab", "--notebooks", str(tmp_path / "nope")])


def test_lab_kernels_get_one_blas_thread_unless_chosen(monkeypatch):
    monkeypatch.delenv("OPENBLAS_NUM_THREADS", raising=False)
    assert cli.kernel_environment()["OPENBLAS_NUM_THREADS"] == "1"
    monkeypatch.setenv("OPENBLAS_NUM_THREADS", "4")
    assert cli.kernel_environment()["OPENBLAS_NUM_THREADS"] == "4"


def test_missing_notebook_folder_is_a_clear_error(tmp_path):
    with pytest.raises(SystemExit, match="does not exist"):
        cli.main(["--notebooks", str(tmp_path / "nope"), "lab"])


@pytest.mark.parametrize(
    "command", [["student", "OUT"], ["slides", "OUT"], ["grade", "SUBS", "--out", "OUT"], ["hub", "--demo=1"]]
)
def test_instructor_commands_without_the_instructor_notebooks_say_where_they_expect_them(
    monkeypatch, tmp_path, command
):
    """An installed package carries no instructor notebook: outside a checkout these commands explain."""
    monkeypatch.setattr(cli, "NOTEBOOKS", tmp_path / "checkout" / "notebooks")
    with pytest.raises(SystemExit) as refused:
        cli.main(command)
    message = str(refused.value)
    assert message.startswith(f"lecture12 {command[0]}: needs the instructor notebooks")
    assert str(tmp_path / "checkout" / "notebooks") in message and "--notebooks DIR" in message
    assert not (tmp_path / "OUT").exists()


@pytest.mark.slow
def test_console_script_is_installed_or_module_runs():
    result = subprocess.run([sys.executable, "-m", "lecture12.cli", "--help"], capture_output=True, text=True)
    assert result.returncode == 0 and "JupyterLab" in result.stdout


@pytest.mark.parametrize("command", ["grade", "review"])
def test_the_command_offers_the_layouts_the_grader_takes(capsys, command):
    from lecture12.grade.inputs import LAYOUTS

    with pytest.raises(SystemExit):
        cli.main([command, "somewhere", "--layout", "bogus"])
    offered = re.search(r"choose from (.*)\)", capsys.readouterr().err).group(1)
    assert tuple(name.strip(" '") for name in offered.split(",")) == LAYOUTS
