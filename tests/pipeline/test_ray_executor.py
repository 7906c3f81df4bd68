"""The Ray executor on failures, as the local pool (tests/test_pool.py): a take whose worker or node Ray lost on every
try comes back as ``Unfinished`` (``WorkerDied``) and the run goes on; an exception the task raises (a bug: bad input
is quarantined inside the task) and Ray's own errors propagate.  On a real cluster (a take whose worker crashes on
every try, a node killed mid-build) it is ``perf/ray_cluster.py``'s: on a local Ray instance one crashing take took
44 s on this loaded 2-core machine, too long for the suite."""

from types import SimpleNamespace

import pytest

from beat2g1.pipeline.executors import RAY_MAX_RETRIES, ray_result
from beat2g1.pool import Unfinished

ray = pytest.importorskip("ray", reason="the Ray executor needs the `ray` extra")
errors = ray.exceptions


def _raising(error: BaseException) -> SimpleNamespace:
    """A stand-in for the ``ray`` module whose ``get`` raises ``error``."""
    def get(ref):
        raise error

    return SimpleNamespace(get=get, exceptions=errors)


@pytest.mark.parametrize("error", [errors.WorkerCrashedError(), errors.NodeDiedError("node 1f2e died"),
                                   errors.OwnerDiedError("ab12", None, ""), errors.OutOfMemoryError("killed")],
                         ids=lambda error: type(error).__name__)
def test_a_task_lost_with_its_worker_or_node_is_unfinished(error):
    outcome = ray_result(_raising(error), object(), "take")
    assert isinstance(outcome, Unfinished) and (outcome.item, outcome.error_type) == ("take", "WorkerDied")
    assert type(error).__name__ in outcome.message and f"of up to {RAY_MAX_RETRIES + 1}" in outcome.message


def test_an_exception_of_the_task_and_rays_own_errors_propagate():
    bug = errors.RayTaskError("_apply", "Traceback ...", KeyError("a bug in the task")).as_instanceof_cause()
    with pytest.raises(KeyError) as caught:  # Ray's error is also an instance of the task's own
        ray_result(_raising(bug), object(), "take")
    assert caught.value is bug
    with pytest.raises(errors.RuntimeEnvSetupError):
        ray_result(_raising(errors.RuntimeEnvSetupError("no such package")), object(), "take")
    assert ray_result(SimpleNamespace(get=lambda ref: 4, exceptions=errors), object(), "take") == 4
