"""A student in a container against one on ``lecture12 hub``: first start, chapter 3's demo, memory.

Both hubs in one run, the same students' actions and the same measure
(``tests/test_class_in_containers.py``'s ``measure``): seconds from the API's start to a ready server (the
first start, which clones the edition into the student's home or volume), seconds to a kernel that shows
chapter 3's demo (``lecture12.widgets.pid_cart()``), and the proportional set size of the student's
processes then (the container's: its tini and everything under it; the one-machine hub's: every process
of the student's Unix user). The container hub is the one the test runs (DockerSpawner, podman, the
chart's wiring); ``lecture12 hub`` runs with a roster of fresh names. Each student is measured once per
round, the two hubs alternating, and the ratios are taken within a round (the box is shared and noisy).

The images come from ``tests/test_images.py``'s build (minutes; its store is removed afterwards), or from
a podman store that already holds them under that module's tags (``--store DIR``). Needs root, podman and
``make hub-env`` (with DockerSpawner). Prints a Markdown table; ``--json FILE`` writes the raw numbers.
Run: ``.venv/bin/python benchmarks/class_in_containers.py [--rounds 2] [--store DIR]``.
"""

from __future__ import annotations

import argparse
import json
import pwd
import statistics
import sys
import types
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

import hub_helpers  # noqa: E402
import test_class_in_containers as containers  # noqa: E402
import test_images  # noqa: E402


def _prepared(store: Path | None):
    if store is None:
        return test_images.start().wait()
    podman = ["podman", "--runtime", "runc", f"--root={store / 'root'}", f"--runroot={store / 'run'}"]
    return types.SimpleNamespace(
        podman=podman, built={k: test_images.IMAGES[k] for k in ("hub", "singleuser")}
    )


def one_round(prepared, number: int) -> dict[str, list[dict]]:
    """Two students on each hub, measured one after the other."""
    with containers.ContainerHub(prepared) as hub:
        boxed = [containers.measure(hub, name, lambda name=name: hub.processes(name)) for name in hub.names]
    names = [f"l12bench{number}a", f"l12bench{number}b"]
    with hub_helpers.Hub(roster=names, cull_idle=3600) as one:

        def pids(name):
            uid = pwd.getpwnam(name).pw_uid
            tree = hub_helpers.process_tree(one.process.pid, uids={uid})
            return [pid for pid in tree if containers.owner(pid) == uid]

        local = [containers.measure(one, name, lambda name=name: pids(name)) for name in names]
    return {"container": boxed, "hub": local}


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--rounds", type=int, default=2, help="rounds of both hubs (%(default)s)")
    parser.add_argument("--store", type=Path, help="a podman store that holds the images already")
    parser.add_argument("--json", type=Path, help="write the raw numbers here")
    args = parser.parse_args()
    if args.rounds < 1:
        parser.error(f"--rounds: expected 1 or more, got {args.rounds}")
    prepared = _prepared(args.store)
    try:
        rounds = [one_round(prepared, number) for number in range(args.rounds)]
    finally:
        test_images.stop()
    if args.json:
        args.json.write_text(json.dumps(rounds, indent=1))
    print("| measure | container (median) | `lecture12 hub` (median) | ratio (median of rounds) |")
    print("| --- | --- | --- | --- |")
    for key, unit in (("start", "s"), ("demo", "s"), ("pss", "MiB")):
        boxed = [m[key] for r in rounds for m in r["container"]]
        local = [m[key] for r in rounds for m in r["hub"]]
        ratios = [
            statistics.median(m[key] for m in r["container"]) / statistics.median(m[key] for m in r["hub"])
            for r in rounds
        ]
        print(
            f"| {key} | {statistics.median(boxed):.1f} {unit} | {statistics.median(local):.1f} {unit} "
            f"| {statistics.median(ratios):.2f} |"
        )


if __name__ == "__main__":
    main()
