"""Search, as a student's uid, everything that user can read under some roots for secret lines.

A forked child drops to the student's uid, gid and groups and walks each root the way the student could
(folders it may list, files it may open) with ``grep -rF`` (every file it can read, binary ones as text)
and, in every git repository it can read, every object (``git cat-file --batch-all-objects``: objects
are compressed, so a plain read would miss a solution in the history). It reports which secret was found
where.
"""

from __future__ import annotations

import json
import os
import pwd
import subprocess
import tempfile

MAX_FOUND = 20


def _forms(secrets) -> list[bytes]:
    """Every secret as it is written and as it appears inside a JSON string (a notebook, a quiz file)."""
    forms = set()
    for secret in secrets:
        forms.add(secret)
        forms.add(json.dumps(secret, ensure_ascii=False)[1:-1])
        forms.add(json.dumps(secret)[1:-1])
    return sorted(f.encode() for f in forms)


def _grep(arguments, forms, data: bytes | None = None) -> list[str]:
    """``grep -F`` (Aho-Corasick, so a thousand secrets over a venv take seconds): the matching files."""
    patterns = b"\n".join(forms) + b"\n"
    with tempfile.NamedTemporaryFile() as listing:  # the child's own file: it has dropped to the student
        listing.write(patterns)
        listing.flush()
        done = subprocess.run(
            ["grep", "-sFl", "--binary-files=text", "-f", listing.name, *arguments],
            input=data,
            capture_output=True,
            env={"PATH": "/usr/bin:/bin", "LC_ALL": "C"},
        )
    return done.stdout.decode(errors="replace").splitlines()


def _which(data: bytes, forms) -> str:
    for form in forms:
        if form in data:
            text = form.decode(errors="replace")
            try:
                return json.loads(f'"{text}"')
            except ValueError:
                return text
    return "?"


def _search(roots, forms) -> dict:
    found, files, gits = [], 0, 0
    for root in roots:
        for folder, dirs, names in os.walk(root, onerror=lambda error: None):
            files += sum(os.access(os.path.join(folder, n), os.R_OK) for n in names)
            if "HEAD" in names and "objects" in dirs:  # a git repository (bare, or a .git folder)
                done = subprocess.run(
                    ["git", "--git-dir", folder, "cat-file", "--batch-all-objects", "--batch"],
                    capture_output=True,
                    env={"PATH": "/usr/bin:/bin", "HOME": "/nonexistent", "GIT_CONFIG_NOSYSTEM": "1"},
                )
                if done.returncode == 0:
                    gits += 1  # objects are compressed: search them as git prints them
                    if _grep(["-"], forms, done.stdout):
                        found.append((f"{folder} (git objects)", _which(done.stdout, forms)))
    for path in _grep(["-r", *roots], forms):  # -r: symlinks are not followed
        try:
            with open(path, "rb") as handle:
                found.append((path, _which(handle.read(), forms)))
        except OSError:
            continue
        if len(found) >= MAX_FOUND:
            break
    return {"found": found, "files": files, "gits": gits}


def search(roots, secrets) -> dict:
    """Search ``roots`` as the current user (every file, every git repository's objects) for ``secrets``.

    Returns what :func:`search_as` returns.
    """
    result = _search([str(r) for r in roots], _forms(secrets))
    result["found"] = [tuple(item) for item in result["found"]]
    return result


def search_as(user: str, roots, secrets) -> dict:
    """As root: search ``roots`` as ``user`` for any of ``secrets``.

    Returns ``{"found": [(path, secret), ...], "files": n_read, "gits": n_repositories}``.
    """
    entry = pwd.getpwnam(user)
    groups = sorted(set(os.getgrouplist(user, entry.pw_gid)))
    forms = _forms(secrets)
    read_end, write_end = os.pipe()
    child = os.fork()
    if child == 0:
        status = 0
        try:
            os.close(read_end)
            os.setgroups(groups)
            os.setgid(entry.pw_gid)
            os.setuid(entry.pw_uid)
            os.chdir("/")
            result = json.dumps(_search([str(r) for r in roots], forms)).encode()
            with os.fdopen(write_end, "wb") as out:
                out.write(result)
        except BaseException:
            status = 1
        finally:
            os._exit(status)
    os.close(write_end)
    with os.fdopen(read_end, "rb") as source:
        data = source.read()
    _, status = os.waitpid(child, 0)
    assert os.waitstatus_to_exitcode(status) == 0, f"the search as {user} failed"
    result = json.loads(data)
    result["found"] = [tuple(item) for item in result["found"]]
    return result
