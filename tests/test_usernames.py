"""Student user names on one machine: the roster's pattern (``accounts.USERNAME``) and the reserved names.

A roster line that names a folder of the class loop's layouts (``submitted``, ``on-time``, ``late``,
``submissions``, ...) would make a student's folder look like that folder to ``collect`` or ``grade``: the
hub refuses it before anything is made, naming the roster's line. A name with a trailing newline, a line
separator or NEL is not a Unix user name either. ``read_roster`` is what ``lecture12 hub --roster`` reads
the roster with. On Zero to JupyterHub, where a student signs up under a name of their choosing, the same
rule is the authenticator's ``username_pattern`` (``deploy/values.yaml``), tried with the real
NativeAuthenticator.
"""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from lecture12.hub import accounts
from lecture12.hub.launch import HubError, read_roster


@pytest.mark.parametrize("name", ["submitted", "on-time", "late", "submissions", "autograded", "feedback"])
def test_a_reserved_name_in_the_roster_is_refused_naming_the_line(tmp_path, name):
    roster = tmp_path / "roster.txt"
    roster.write_text(f"# the class\nada\n{name}  # this one\ngrace\n")
    with pytest.raises(HubError) as caught:
        read_roster(roster)
    message = str(caught.value)
    assert f"--roster {roster}, line 3: {name!r} is reserved" in message
    assert "give this student another user name" in message


@pytest.mark.parametrize("name", ["ada\n", "ada\u2028", "ada\x85", "Ada", "-ada", "a" * 32, "ada/x", ""])
def test_a_name_that_is_not_a_portable_unix_user_name_is_refused(name):
    with pytest.raises(ValueError, match=r"--instructor: expected a Unix user name"):
        accounts.validate_username(name, where="--instructor")


def test_an_ordinary_roster_is_read():
    assert accounts.validate_username("student_1-b") == "student_1-b"


def test_zero_to_jupyterhub_refuses_a_sign_up_under_a_reserved_or_line_breaking_name():
    from jupyterhub import orm
    from nativeauthenticator import NativeAuthenticator
    from traitlets.config import Config

    values = yaml.safe_load((Path(__file__).parents[1] / "deploy" / "values.yaml").read_text())
    options = values["hub"]["config"]
    assert options["Authenticator"]["username_pattern"] == accounts.HUB_USERNAME_PATTERN
    config = Config({key: options[key] for key in ("Authenticator", "NativeAuthenticator")})
    authenticator = NativeAuthenticator(config=config, db=orm.new_session_factory("sqlite://")())
    password = "a-long-enough-secret-4417"
    for name in ("submitted", "on-time", "eve\u2028x", "eve\x85x", "ada\n", "-ada", "a" * 32):
        assert authenticator.create_user(name, password) is None, name
    assert authenticator.create_user("student_1-b", password) is not None
