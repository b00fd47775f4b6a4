"""The local "processes" scheduler of the studies (sweep, robustness, tune): where its workers
come from and how it hands them work (uavland.simulation.ensemble.process_pool)."""

from __future__ import annotations

import os
import time

import pytest
from python_runs import MAIN_LAW, run_python

from uavland.simulation.ensemble import process_pool
from uavland.studies.execution import batches, run_batches


def _pid_after(batch: list, seconds: float) -> list[int]:
    time.sleep(seconds)
    return [os.getpid()] * len(batch)


def test_each_worker_takes_one_batch_at_a_time():
    """Dask's default chunksize (6) gave one worker every one of four ready batches; a study's
    last batches then ran on one worker while the other waited. Now both take them."""
    pids: dict[int, int] = {}
    run_batches(
        _pid_after,
        batches(list(range(4)), 2, 1),
        (0.5,),
        scheduler="processes",
        num_workers=2,
        on_done=lambda batch, out: pids.update(zip(batch, out, strict=True)),
    )
    assert sorted(pids) == [0, 1, 2, 3]
    assert len(set(pids.values())) == 2
    assert os.getpid() not in pids.values()


def test_the_workers_fork_from_the_warm_fork_server():
    """simulate_many's fork server (uavland imported, Table I's kernels loaded) starts them."""
    with process_pool(1) as pool:
        assert pool._mp_context.get_start_method() == "forkserver"


STUDY = """
from uavland.scenario import builtins
from uavland.studies.robustness import robustness
study = robustness(builtins.paper(), 3, out="study", num_workers=2, report=False)
print("done", len(study.rows), study.ran)
"""


@pytest.mark.parametrize("how", ["stdin", "script"])
def test_a_study_runs_from_stdin_and_from_a_script_without_the_guard(tmp_path, how):
    """Before: code from stdin made the workers look for a file named <stdin>, and a script
    without `if __name__ == "__main__":` ran again in every worker (BrokenProcessPool)."""
    proc = run_python(tmp_path, how, STUDY)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.splitlines() == ["done 3 3"]


STUDY_OF_MINE = """
from uavland.scenario import builtins
from uavland.studies import {module}

base = builtins.paper()
settings = base.simulation.model_copy(update={{"law": "mine"}})
base = base.model_copy(update={{"simulation": settings}})
{call}
"""

CALLS = {
    "robustness": ('robustness.robustness(base, 3, out="study", report=False)', "study"),
    "sweep": ("sweep.run([base], t_end=1.0)", None),
    "tune": ('tuning.tune(base, 2, out="tuned", report=False)', "tuned"),
}


@pytest.mark.parametrize("study", sorted(CALLS))
@pytest.mark.parametrize("how", ["stdin", "script"])
def test_a_study_needing_the_main_module_says_so_in_one_line(tmp_path, how, study):
    """A law registered in a script without the guard, or in code from stdin: the workers,
    started without the main module, would not know it (before: every trial a traceback,
    "unknown law 'mine'"). Now one line names the fix, before anything is written."""
    module = "tuning" if study == "tune" else study
    call, folder = CALLS[study]
    proc = run_python(tmp_path, how, MAIN_LAW + STUDY_OF_MINE.format(module=module, call=call))
    assert proc.returncode == 1
    fix = {
        "script": 'put the call under `if __name__ == "__main__":`',
        "stdin": "save the code to a file and run that",
    }[how]
    last = proc.stderr.strip().splitlines()[-1]
    assert last.startswith(f"RuntimeError: {study}: the runs need the law 'mine' (registered in")
    assert fix in last and last.endswith('(or pass scheduler="synchronous" to run in this process)')
    assert folder is None or not (tmp_path / folder).exists()
