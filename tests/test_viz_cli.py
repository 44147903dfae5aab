"""`ft-ompl view`: pages from plan files of every method and from scenarios; exit codes."""

import json

import pytest

from ft_ompl.cli import view as cli  # the view command waits for Ctrl-C in cli.view
from ft_ompl.cli import main


def _run(argv):
    try:
        return main(argv)
    except SystemExit as exc:  # argparse usage errors
        return exc.code


@pytest.mark.parametrize("name", ["surface", "rrtconnect", "pk", "alternates", "pa10", "scenario"])
def test_view_html_from_every_method_and_a_scenario(viz_plans, tmp_path, capsys, name):
    out = tmp_path / f"{name}.html"
    assert _run(["view", str(viz_plans["files"][name]), "--html", str(out), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["html"] == str(out) and out.stat().st_size == data["bytes"] > 0.8e6
    assert (data["failure"] is not None) == (name in ("surface", "pk", "alternates"))
    assert (data["frames"] > 0) == (name in ("surface", "rrtconnect", "pk", "alternates"))
    if name in ("pk", "alternates"):
        # A real pk plan file recovers through its certificate; the generic file through its list.
        assert data["method"] == "pk"
        assert data["failure"]["recovery"] == ("certificate" if name == "pk" else "plan file")


def test_view_failure_projection_and_figure(viz_plans, tmp_path, capsys):
    from conftest import colour_fraction, png_pixels

    out, fig = tmp_path / "f.html", tmp_path / "f.png"
    argv = ["view", str(viz_plans["files"]["surface"]), "--html", str(out), "--failure", "0.2", "3",
            "--joints", "3", "1", "2", "--plot", str(fig)]
    assert _run(argv) == 0
    text = capsys.readouterr().out
    assert "joint 3 locks" in text and "x = q3" in text and str(out) in text
    assert fig.stat().st_size > 20_000
    pixels = png_pixels(fig, (1500, 960))  # plot_view's figure: start, goal, surface, recovery drawn
    for colour in ("#2ca02c", "#d62728", "#9467bd", "#ff7f0e"):
        assert colour_fraction(pixels, colour) > 5e-5, colour
    assert _run(["view", str(viz_plans["files"]["surface"]), "--html", str(out), "--no-failure", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["failure"] is None


def test_view_live_server_prints_its_url(viz_plans, capsys, monkeypatch):
    from ft_ompl.viz import meshcat_scene

    servers = []

    def spy(*a, **kw):
        vis, url, info = serve(*a, **kw)
        servers.append(vis.window.server_proc)
        return vis, url, info

    serve = meshcat_scene.serve
    monkeypatch.setattr(meshcat_scene, "serve", spy)
    monkeypatch.setattr(cli, "_wait_for_interrupt", lambda: None)  # instead of waiting for Ctrl-C
    try:
        assert _run(["view", str(viz_plans["files"]["scenario"]), "--json"]) == 0
        data = json.loads(capsys.readouterr().out)
        assert data["url"].startswith("http://127.0.0.1:") and data["method"] is None
    finally:
        for proc in servers:
            proc.kill()
            proc.wait(timeout=10)


@pytest.mark.parametrize("args", [
    ["/nonexistent/plan.json"],
    ["{plan}", "--failure", "1.5", "1"],
    ["{plan}", "--failure", "0.5", "4"],
    ["{plan}", "--failure", "0.5", "one"],
    ["{plan}", "--joints", "1", "2", "2"],
    ["{plan}", "--joints", "1", "2"],
    ["{plan}", "--meshes", "shiny"],
    ["{plan}", "--html", "/nonexistent/dir/out.html"],
    ["{readme}"],
])
def test_view_bad_input_exit_2_one_line(viz_plans, capsys, args):
    readme = viz_plans["files"]["scenario"].parent.parent / "README.md"
    argv = ["view"] + [a.format(plan=viz_plans["files"]["surface"], readme=readme) for a in args]
    if "--html" not in argv:
        argv += ["--html", "/tmp/ft_ompl_view_never_written.html"]
    assert _run(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err


def test_plan_plot_draws_the_plan(tmp_path, capsys):
    from conftest import colour_fraction, png_pixels

    from pathlib import Path

    scenario = Path(__file__).parent.parent / "scenarios" / "planar3r_corridor.toml"
    fig = tmp_path / "plan.png"
    assert _run(["plan", str(scenario), "--plot", str(fig)]) == 0
    assert "plot:" in capsys.readouterr().out and fig.stat().st_size > 20_000
    pixels = png_pixels(fig, (1500, 960))
    for colour in ("#2ca02c", "#d62728", "#9467bd", "#ff9900"):  # start, goal, surface, window
        assert colour_fraction(pixels, colour) > 5e-5, colour
