"""Search, as a student's uid, everything that user can read under some roots for secret lines.

A forked child drops to the student's uid, gid and groups and walks each root the way the student could
(folders it may list, files it may open). It reads every regular file (up to ``MAX_BYTES``) and, in every
git repository it can read, every object (``git cat-file --batch-all-objects``: objects are compressed,
so a plain read would miss a solution in the history). It reports which secret was found where.
"""

from __future__ import annotations

import json
import os
import pwd
import re
import subprocess

MAX_BYTES = 64 << 20
MAX_FOUND = 20


def _pattern(secrets) -> re.Pattern:
    """One regex for every secret, as it is written and as it appears inside a JSON string (a notebook)."""
    forms = set()
    for secret in secrets:
        forms.add(secret)
        forms.add(json.dumps(secret, ensure_ascii=False)[1:-1])
        forms.add(json.dumps(secret)[1:-1])
    return re.compile(b"|".join(re.escape(f.encode()) for f in sorted(forms, key=len, reverse=True)))


def _decode(match: bytes) -> str:
    text = match.decode(errors="replace")
    try:
        return json.loads(f'"{text}"')
    except ValueError:
        return text


def _search(roots, pattern: re.Pattern) -> dict:
    found, files, gits = [], 0, 0

    def hit(where, data):
        match = pattern.search(data)
        if match:
            found.append((where, _decode(match.group())))

    for root in roots:
        for folder, dirs, names in os.walk(root, onerror=lambda error: None):
            if "HEAD" in names and "objects" in dirs:  # a git repository (bare, or a .git folder)
                done = subprocess.run(
                    ["git", "--git-dir", folder, "cat-file", "--batch-all-objects", "--batch"],
                    capture_output=True,
                    env={"PATH": "/usr/bin:/bin", "HOME": "/nonexistent", "GIT_CONFIG_NOSYSTEM": "1"},
                )
                if done.returncode == 0:
                    gits += 1
                    hit(f"{folder} (git objects)", done.stdout)
            for name in names:
                path = os.path.join(folder, name)
                if os.path.islink(path) or not os.path.isfile(path):
                    continue
                try:
                    with open(path, "rb") as handle:
                        data = handle.read(MAX_BYTES)
                except OSError:
                    continue
                files += 1
                hit(path, data)
                if len(found) >= MAX_FOUND:
                    return {"found": found, "files": files, "gits": gits}
    return {"found": found, "files": files, "gits": gits}


def search_as(user: str, roots, secrets) -> dict:
    """As root: search ``roots`` as ``user`` for any of ``secrets``.

    Returns ``{"found": [(path, secret), ...], "files": n_read, "gits": n_repositories}``.
    """
    entry = pwd.getpwnam(user)
    groups = sorted(set(os.getgrouplist(user, entry.pw_gid)))
    pattern = _pattern(secrets)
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
            result = json.dumps(_search([str(r) for r in roots], pattern)).encode()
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
