"""The viewer animates a plan with a trajectory (plan --trajectory) at the trajectory's clock."""

import math


from ft_ompl.runtime.trajectory import plan_trajectory
from ft_ompl.viz.content import view_content, view_from_plan_data


def _frames(content):
    import meshcat

    from ft_ompl.viz.meshcat_scene import RecordingWindow, build_scene

    return build_scene(meshcat.Visualizer(window=RecordingWindow()), content, joint_space=False)


def test_animation_runs_at_the_trajectory_clock(viz_plans):
    from ft_ompl.planfile.format import plan_to_json

    result = viz_plans["surface"]
    traj = plan_trajectory(result)
    result.trajectory = traj
    try:
        data = plan_to_json(result)
        content = view_content(result.scenario, result, show_failure=False, manifolds=False)
    finally:
        result.trajectory = None
    info = _frames(content)
    fps = info.fps
    hold = int(0.5 * fps)
    assert info.frames == hold + len(range(math.ceil(traj.duration * fps - 1e-9))) + 1 + 2 * hold
    assert "real time" in " ".join(info.lines)
    # From the plan file, with a failure: real time too, and longer than the nominal motion alone.
    with_failure = _frames(view_from_plan_data(data, manifolds=False))
    assert with_failure.frames > info.frames and "real time" in " ".join(with_failure.lines)
    plain = _frames(view_content(result.scenario, result, show_failure=False, manifolds=False))
    assert "real time" not in " ".join(plain.lines)


def test_a_lock_at_speed_brakes_then_recovers_at_the_trajectory_clock(viz_plans, tmp_path):
    """`view --lock-at-speed`: the arm runs the nominal trajectory up to the lock, then the
    run-time recovery's trajectory (braking at the limits first) at the same clock, no pause."""
    import json

    import numpy as np

    from ft_ompl.cli import main
    from ft_ompl.planfile.format import plan_to_json
    from ft_ompl.runtime.brake_safety import brake_safe_trajectory

    result = viz_plans["surface"]
    traj = brake_safe_trajectory(result)[0]
    t = 0.5 * traj.duration
    joint = result.scenario.robot.failure_prone[-1]
    result.trajectory = traj
    try:
        content = view_content(result.scenario, result, lock_at_speed=(t, joint), manifolds=False)
        data = plan_to_json(result)
    finally:
        result.trajectory = None
    fv = content.failure
    q, v = traj.at(t)
    v[joint] = 0.0
    assert fv.time == t and fv.source == "certificate" and fv.valid and fv.braking_s > 0
    assert np.allclose(fv.configuration, q) and np.all(fv.trajectory.q[:, joint] == q[joint])
    assert np.allclose(fv.trajectory.qd[0], v) and np.abs(v).max() > 0.1
    info = _frames(content)
    fps, hold = info.fps, int(0.5 * info.fps)
    recovery_frames = len(np.arange(0.0, fv.trajectory.duration, 1.0 / fps))  # its first frame is the lock's
    assert info.frames == hold + math.ceil(t * fps - 1e-9) + 1 + recovery_frames + 2 * hold
    assert "moving; braking" in " ".join(info.lines)

    with_trajectory = tmp_path / "timed.json"
    with_trajectory.write_text(json.dumps(data))
    page = tmp_path / "lock.html"
    assert main(["view", str(with_trajectory), "--lock-at-speed", f"{t}", f"{joint + 1}", "--html", str(page)]) == 0
    assert page.stat().st_size > 0
    plain = viz_plans["files"]["surface"]  # no trajectory stored: refused, naming what is missing
    assert main(["view", str(plain), "--lock-at-speed", "0.1", "1", "--html", str(page)]) == 2
    assert main(["view", str(with_trajectory), "--lock-at-speed", "0.1", "1", "--failure", "0.5", "1",
                 "--html", str(page)]) == 2
