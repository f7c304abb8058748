"""The incremental build: plan, run the jobs (in worker processes when there are several), record them."""

from __future__ import annotations

import multiprocessing
import os
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

from lecture12.slides._deck import render_deck
from lecture12.slides._plan import (
    Built,
    Deck,
    Failed,
    Job,
    SlideBuildError,
    copy_assets,
    plan,
    read_manifest,
    record,
    select,
    write_index,
)


def build(
    notebook_dir,
    outdir,
    *,
    chapters=None,
    show_solutions: bool = False,
    jobs: int | None = None,
    force: bool = False,
    timeout: int = 600,
) -> list[Deck]:
    """Build a reveal.js deck for each chapter notebook into ``outdir``, plus ``outdir/index.html``.

    Parameters
    ----------
    notebook_dir : path
        The folder of ``NN_slug.ipynb`` chapter notebooks. Their kernels run with it as working directory.
    outdir : path
        Where the decks, their ``assets/`` and ``index.html`` go (created if missing).
    chapters : list of int, optional
        Only these chapter numbers (default: every chapter notebook of ``notebook_dir``).
    show_solutions : bool
        Show the exercise solutions (the solution cells' regions); hidden by default.
    jobs : int, optional
        How many chapters to build at once (default: the number of CPUs, at most 2).
    force : bool
        Rebuild even the chapters whose notebook and package code have not changed.
    timeout : int
        Seconds one cell may run.

    Returns
    -------
    list of Deck
        One per selected chapter, in chapter order, saying whether it was rebuilt.

    Raises
    ------
    SlideBuildError
        If a chapter failed to build (after the others were built and the index written).
    """
    if not isinstance(show_solutions, bool):
        raise TypeError(f"show_solutions: expected True or False, got {show_solutions!r}")
    if jobs is not None and (not isinstance(jobs, int) or jobs < 1):
        raise ValueError(f"jobs: expected a positive integer or None, got {jobs!r}")
    if isinstance(timeout, bool) or not isinstance(timeout, int) or timeout < 1:
        raise ValueError(f"timeout: expected a positive number of seconds, got {timeout!r}")
    selected = select(notebook_dir, chapters)
    outdir = Path(outdir)
    if outdir.exists() and not outdir.is_dir():
        raise ValueError(
            f"outdir: expected a folder (or a path to create one at), got the file {str(outdir)!r}"
        )
    outdir.mkdir(parents=True, exist_ok=True)
    copy_assets(outdir / "assets")

    manifest = read_manifest(outdir)
    decks, todo = plan(
        selected, outdir, manifest, show_solutions=show_solutions, force=force, timeout=timeout
    )
    failures = []
    for result in _run(todo, jobs):
        if isinstance(result, Failed):
            failures.append(result.message)
        else:
            decks[result.job.chapter] = record(manifest, outdir, result)
    write_index(outdir, manifest)
    if failures:
        raise SlideBuildError("\n\n".join(failures))
    return [decks[n] for n in sorted(decks)]


def _run(todo: list[Job], jobs: int | None):
    """Build the chapters in ``todo``, in worker processes when there are several."""
    workers = min(jobs or min(2, os.cpu_count() or 1), len(todo))
    if workers <= 1:
        for job in todo:
            yield run_job(job)
        return
    # spawn, not fork: the parent may hold threads (a Jupyter kernel's, pytest's) that fork would copy
    with ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn")) as pool:
        futures = [pool.submit(run_job, job) for job in todo]
        for future in as_completed(futures):
            yield future.result()


def run_job(job: Job) -> Built | Failed:
    """Build one chapter (in a worker process); an error comes back as text, which always pickles."""
    start = time.perf_counter()
    try:
        page, title, slides = render_deck(
            job.notebook, chapter=job.chapter, show_solutions=job.show_solutions, timeout=job.timeout
        )
    except Exception as error:  # reported with the chapter's name by build()
        return Failed(job, f"chapter {job.chapter} ({job.notebook.name}): {type(error).__name__}: {error}")
    temporary = job.target.with_suffix(".html.part")
    temporary.write_text(page, encoding="utf-8")
    temporary.replace(job.target)
    return Built(job, title, slides, time.perf_counter() - start)
