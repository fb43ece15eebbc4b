# SPDX-License-Identifier: GPL-3.0-or-later
"""The bake worker's life (``aurora_addon/baking.py``): what the main thread reads of a job that
finished, failed, was cancelled or reported progress, and the ``blender -b`` progress lines.

Loaded from this checkout's source (:mod:`addon_source`), so ``make mutate`` can mutate it; the jobs are the module's own classes, given work that
ends in each way a bake can end.
"""

from __future__ import annotations

import threading
import time
from pathlib import Path

from addon_source import load

baking = load("baking")


class Cancelled(Exception):
    pass


class Job(baking.WorkerJob):
    thread_name = "aurora-test-job"

    def __init__(self, work):
        super().__init__()
        self.work = work

    def _cancelled_error(self):
        return Cancelled

    def _work(self):
        return self.work(self)


def test_a_finished_job():
    def work(job):
        time.sleep(0.02)
        return {"points": 3, "thread": threading.current_thread().name}

    job = Job(work)
    assert (job.done, job.stats, job.error, job.cancelled, job.seconds) == (False, None, None, False, 0.0)
    job.join()  # not started: returns at once
    job.start().join(10.0)
    assert job.done and job.error is None and not job.cancelled
    assert job.stats == {"points": 3, "thread": "aurora-test-job"}  # ran in its own thread
    assert 0.02 <= job.seconds < 10.0
    assert job._thread.daemon  # a bake in flight never keeps Blender from quitting


def test_join_waits_no_longer_than_asked():
    release = threading.Event()
    job = Job(lambda job: release.wait(10.0) and {}).start()
    job.join(0.05)
    assert not job.done  # still running: join gave up after its timeout
    release.set()
    job.join(10.0)
    assert job.done


def test_how_a_job_fails_or_is_cancelled():
    def raising(error):
        def work(job):
            raise error

        return work

    bad = Job(raising(ValueError("seed = -1 is invalid")))
    bad.run()
    assert bad.done and bad.error == "seed = -1 is invalid" and bad.stats is None  # shown as is
    disk = Job(raising(OSError("disk full")))
    disk.run()
    assert disk.error == "disk full"
    bug = Job(raising(KeyError("grid")))
    bug.run()
    assert bug.done and bug.error == "KeyError: 'grid'"  # unexpected: its type is named
    stop = Job(raising(Cancelled()))
    stop.run()
    assert stop.done and stop.cancelled and stop.error is None


def test_cancel_reaches_the_running_work():
    def work(job):
        while not job._cancel.wait(0.01):
            pass
        raise Cancelled

    job = Job(work).start()
    job.cancel()
    job.join(10.0)
    assert job.done and job.cancelled


def test_bake_job_progress_and_stderr_lines(capsys):
    class Steps(baking.BakeJob):
        def _work(self):
            for f in (0.0, 0.05, 0.1, 0.15, 0.5, 0.95, 1.0):
                self._report(f, f"step {f}")
            return {"points": 1}

    params, report = object(), lambda f, m: None
    carried = baking.BakeJob(params, "/nonexistent/aurora_x.vdb", on_progress=report)
    assert carried.params is params and carried.path == Path("/nonexistent/aurora_x.vdb")
    assert carried.on_progress is report
    job = Steps(None, "/nonexistent/aurora_x.vdb")
    assert (job.progress, job.message, job.thread_name) == (0.0, "queued", "aurora-bake")
    seen = []
    job.on_progress = lambda f, m: seen.append((f, m))
    job.run()
    assert (job.progress, job.message) == (1.0, "step 1.0") and len(seen) == 7
    baking.run_with_stderr_progress(Steps(None, "/nonexistent/aurora_x.vdb"), "rays")
    lines = capsys.readouterr().err.splitlines()
    # a line when 10 points have passed since the last one, and at the end (15 % is not)
    assert lines == [
        "aurora bake rays:   0% step 0.0",
        "aurora bake rays:  10% step 0.1",
        "aurora bake rays:  50% step 0.5",
        "aurora bake rays:  95% step 0.95",
        "aurora bake rays: 100% step 1.0",
    ]
