"""GraspTask state machine without the simulator: overrun policy, start-up."""
import numpy as np

from geograsp_controller.arm_model import load_arm_model
from geograsp_controller.grasp_task import ABORTED, HOME, JOINT_TRACKING, OVERRUN_ABORT, GraspTask, TaskConfig
from geograsp_controller.object_estimator import ObjectEstimator
from geograsp_controller.surfaces import PlaneSurface

ARM = load_arm_model()
PERIOD = 0.004


def _task(**config) -> GraspTask:
    surface = PlaneSurface(normal=np.array([0.0, 0.0, 1.0]), offset=0.30)
    return GraspTask(ARM, surface, TaskConfig(**config), period=PERIOD)


def _run(task: GraspTask, overruns, t0: float = 0.0) -> float:
    estimator = ObjectEstimator()
    t = t0
    for overrun in overruns:
        out = task.step(t, ARM.home.copy(), np.zeros(7), estimator, overrun=overrun)
        assert out is not None and np.all(np.isfinite(out.q))
        t += PERIOD
    return t


def test_a_short_stall_is_counted_but_does_not_abort():
    """Pass: 60 overrunning cycles in a row (240 ms of a stalled machine) inside a 1 s window do not
    stop the task."""
    task = _task(overrun_window=1.0, max_overrun_fraction=0.5)
    _run(task, [False] * 300 + [True] * 60 + [False] * 300)
    assert task.state in (JOINT_TRACKING, HOME)


def test_sustained_overruns_abort_the_task_and_hold_still():
    """Pass: when more than half of the last second's cycles overran, the task goes to OVERRUN_ABORT with
    result ABORTED and from then on commands zero velocity at the last setpoint."""
    task = _task(overrun_window=1.0, max_overrun_fraction=0.5)
    window = round(1.0 / PERIOD)
    _run(task, [True, False, True] * (window // 3 + 1))      # two thirds overran
    assert task.state == OVERRUN_ABORT and task.result == ABORTED
    assert "of the last 250 control cycles overran" in task.transitions[-1][3]
    held = task.q_cmd.copy()
    out = task.step(100.0, ARM.home.copy(), np.zeros(7), ObjectEstimator())
    assert np.array_equal(out.q, held) and not np.any(out.qd)


def test_half_or_fewer_overruns_never_abort():
    """Pass: exactly half of the cycles overrunning, for 3 s, is below the threshold."""
    task = _task(overrun_window=1.0, max_overrun_fraction=0.5)
    _run(task, [True, False] * 375)
    assert task.state != OVERRUN_ABORT
