"""Matplotlib figures of view content: files are written and the panels hold what they should."""

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from ft_ompl.viz.content import load_view  # noqa: E402
from ft_ompl.viz.figures import draw_joint_space, draw_projection, draw_workspace, plot_plan, plot_view  # noqa: E402


@pytest.mark.parametrize("name", ["surface", "rrtconnect", "pk", "pa10"])
def test_plot_view_writes_a_figure(viz_plans, tmp_path, name):
    from conftest import colour_fraction, png_pixels

    out = plot_view(load_view(viz_plans["files"][name]), tmp_path / f"{name}.png")
    assert out.stat().st_size > 20_000
    # A 15 x 9.6 in figure at 100 dpi; the start (green) and goal (red) marks and manifolds are drawn.
    pixels = png_pixels(out, (1500, 960))
    assert colour_fraction(pixels, "#2ca02c") > 1e-4 and colour_fraction(pixels, "#d62728") > 1e-4
    if name != "pa10":  # a nominal path (blues: the arm snapshots and the path in joint space)
        assert colour_fraction(pixels, "#1f77b4", tol=40) > 1e-4


def test_plot_plan_from_a_result(viz_plans, tmp_path):
    from conftest import colour_fraction, png_pixels

    out = plot_plan(viz_plans["surface"], tmp_path / "plan.png", failure=(0.4, 2))
    assert out.stat().st_size > 20_000
    pixels = png_pixels(out, (1500, 960))
    # The certificate: surface web (purple) and window (amber), and the recovery path (orange).
    assert colour_fraction(pixels, "#9467bd") > 1e-4 and colour_fraction(pixels, "#ff9900") > 1e-4
    assert colour_fraction(pixels, "#ff7f0e") > 5e-5
    # The same plan without a failure shown has no recovery path: (almost) no recovery orange.
    plain = png_pixels(plot_view(load_view(viz_plans["files"]["surface"], show_failure=False), tmp_path / "p.png"))
    assert colour_fraction(plain, "#ff7f0e") < 1e-5 and colour_fraction(plain, "#9467bd") > 1e-4


def test_projection_panel_draws_the_certificate(viz_plans):
    content = load_view(viz_plans["files"]["surface"], failure=(0.5, 0))
    fig, ax = plt.subplots()
    draw_projection(ax, content, 0, 1)
    theta = np.degrees(content.plan.theta_s[:2])
    # θs is marked, the hyperplane lines q1 = θs_1 and q2 = θs_2 and the locked value are drawn,
    # and the start manifold (shifted to θs) passes through θs.
    xs = [line.get_xdata() for line in ax.lines]
    ys = [line.get_ydata() for line in ax.lines]
    assert any(len(x) == 1 and np.allclose([x[0], y[0]], theta) for x, y in zip(xs, ys))
    vertical = {round(float(x[0]), 6) for x in xs if len(x) == 2 and x[0] == x[1]}
    assert round(float(theta[0]), 6) in vertical
    assert round(float(np.degrees(content.failure.value)), 6) in vertical
    start = [np.column_stack([x, y]) for x, y, line in zip(xs, ys, ax.lines) if line.get_color() == "#2ca02c"]
    assert min(float(np.linalg.norm(p - theta, axis=1).min()) for p in start) < 1e-6
    plt.close(fig)


def test_panels_compose_into_other_figures(viz_plans):
    content = load_view(viz_plans["files"]["pa10_scenario"])
    sc, n = content.scenario, content.robot.n
    fig = plt.figure()
    ws = fig.add_subplot(1, 2, 1, projection="3d")
    js = fig.add_subplot(1, 2, 2, projection="3d")
    draw_workspace(ws, content)
    draw_joint_space(js, content)
    # Workspace: one wireframe per sphere, every vertex on that sphere; then the task frames' axes.
    assert len(sc.obstacles) == 10 and len(ws.collections) == len(sc.obstacles) + 6
    for o, wire in zip(sc.obstacles, ws.collections):
        pts = np.concatenate([np.asarray(seg) for seg in wire._segments3d])
        assert np.linalg.norm(pts - o.center, axis=1) == pytest.approx(o.radius, rel=1e-9)
    # The arm at the start (green) and goal (red) configurations: base, n joints and the tool tip,
    # the tip on the task point; the task points themselves are marked.
    lines = {(line.get_color(), len(line.get_data_3d()[0])): np.array(line.get_data_3d()).T for line in ws.lines}
    assert set(lines) == {("#2ca02c", n + 2), ("#d62728", n + 2), ("#2ca02c", 1), ("#d62728", 1)}
    for color, q, tp in (("#2ca02c", content.start_config, sc.start), ("#d62728", content.goal_config, sc.goal)):
        arm = lines[(color, n + 2)]
        assert arm == pytest.approx(content.robot.chain_points_at(q), abs=1e-12)
        assert arm[-1] == pytest.approx(tp.position, abs=1e-6) and lines[(color, 1)][0] == pytest.approx(tp.position)
        assert arm[0] == pytest.approx([0.0, 0.0, 0.0])
    # Joint space: the two configurations as points, projected on q1..q3, in degrees.
    marks = {tuple(np.round(c.get_facecolor()[0][:3], 3)): np.array(c._offsets3d).T[0] for c in js.collections}
    assert len(js.collections) == 2 and not js.lines  # no manifolds traced for the 7-joint arm, no plan
    assert marks[(0.173, 0.627, 0.173)] == pytest.approx(np.degrees(content.start_config[:3]))
    assert marks[(0.839, 0.153, 0.157)] == pytest.approx(np.degrees(content.goal_config[:3]))
    assert (js.get_xlabel(), js.get_ylabel(), js.get_zlabel()) == ("q1 (deg)", "q2 (deg)", "q3 (deg)")
    plt.close(fig)
