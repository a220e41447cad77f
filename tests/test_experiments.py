"""The experiment suite's runner and report on a miniature experiment: real collection in the
reaching lab, real inverse-model training and real reaching episodes, at tiny counts."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from robonet.cli import main
from robonet.experiments.report import bootstrap_difference, summarize, verdict, write_report
from robonet.experiments.runner import Workspace, read_json, run_experiments
from robonet.experiments.spec import Cell, Comparison, Data, Evaluation, Experiment, Training
from robonet.experiments.suite import EXPERIMENTS
from robonet.sim.cameras import NAMED_CAMERAS

CAMS = ("sim081", "sim103")


def mini() -> Experiment:
    base = Training("pre", Data(("sawyer",), 3, CAMS), 30)
    tuned = Training("tuned", Data(("kuka",), 2, CAMS), 20, init=base, lr=3e-4)
    alone = Training("alone", Data(("kuka",), 2, CAMS), 30)
    seen = (Evaluation("kuka", "seen", CAMS, tasks=2),)
    return Experiment("mini", "Mini", "Does it run?", (Cell("tuned", tuned, seen), Cell("alone", alone, seen)),
                      (Comparison("mini_gain", "tuned", "alone", paper=0.3),), paper={"tuned": "40%"}, seeds=(0,))


def mini_push() -> Experiment:
    """Pushing at tiny counts: starts of two robots, one fine-tuned on, the oracle on one task."""
    def starts(robot: str, n: int) -> Data:
        return Data((robot,), n, ("workspace-top",), 4000, "push", 0.015)

    base = Training("pre", starts("sawyer", 2), 40, batch_size=64)
    tuned = Training("tuned", starts("widowx", 2), 20, init=base, lr=5e-4, batch_size=64)
    alone = Training("alone", starts("widowx", 2), 40, batch_size=64)
    seen = (Evaluation("widowx", "seen", ("workspace-top",), tasks=2, task="push", baseline_tasks=1,
                       push_weight=1.0, push_path_weight=3.0),)
    return Experiment("mini-push", "Mini push", "Does it push?",
                      (Cell("tuned", tuned, seen), Cell("alone", alone, seen)),
                      (Comparison("mini_push_gain", "tuned", "alone", paper=0.3),), seeds=(0,))


@pytest.fixture(scope="module")
def finished(tmp_path_factory) -> Workspace:
    ws = Workspace(tmp_path_factory.mktemp("suite"))
    run_experiments(ws, [mini()], workers=1, progress=False)
    return ws


@pytest.mark.slow
def test_a_run_collects_trains_and_evaluates_every_cell(finished: Workspace) -> None:
    exp = mini()
    pool = finished.pool(exp.cells[0].training.data)
    # The fine-tuned run and the scratch run select the same kuka trajectories from one pool.
    for cell in exp.cells:
        data = finished.data(cell.training.data)
        linked = sorted(p.name for p in data.glob("*.hdf5"))
        assert linked == ["sim_kuka_traj00000.hdf5", "sim_kuka_traj00001.hdf5"]
        assert os.path.samefile(data / linked[0], pool / linked[0])
        done = finished.done(cell.training, 0)
        assert done["steps"] == cell.training.steps and (finished.run(cell.training, 0) / "last.pt").exists()
    assert finished.done(exp.cells[0].training.init, 0) is not None  # the pretraining ran first
    summary, detail = summarize(finished, [exp])
    assert set(summary) == {"mini_gain", "mini_gain_se"}
    rows = {r["cell"]: r for r in detail["mini"]["rows"]}
    assert rows["tuned"]["tasks_per_seed"] == 2 and 0 <= rows["tuned"]["success"] <= 1
    spent = [finished.done(t, 0) for t in exp.cells[0].training.runs()]  # the pretraining counts too
    assert rows["tuned"]["cpu_minutes_per_seed"] == pytest.approx(sum(d["seconds"] * d["threads"] for d in spent) / 60)
    assert rows["tuned"]["oracle"]["success"] == 1.0  # the straight-line oracle reaches kuka's goals
    assert summary["mini_gain"] == pytest.approx(rows["tuned"]["success"] - rows["alone"]["success"])


@pytest.mark.slow
def test_a_finished_run_recomputes_nothing_and_an_interrupted_one_resumes(finished: Workspace) -> None:
    from robonet.train import TrainConfig, train

    exp = mini()
    stamps = {p: p.stat().st_mtime_ns for p in finished.root.rglob("*.json")}
    run_experiments(finished, [exp], workers=1, progress=False)
    assert {p: p.stat().st_mtime_ns for p in finished.root.rglob("*.json")} == stamps

    # A longer budget is another run; stop it half way, as a killed session would.
    longer = Training("alone", Data(("kuka",), 2, CAMS), 40)
    cell = Cell("alone", longer, exp.cells[1].evaluations)
    again = Experiment("mini", "Mini", "", (cell,), (), seeds=(0,))
    out = finished.run(longer, 0)
    assert out != finished.run(exp.cells[1].training, 0)
    cfg = TrainConfig(data=str(finished.data(longer.data)), out=str(out), model="inverse", steps=40, batch_size=32,
                      lr=1e-3, val_every=1000, checkpoint_every=500, gif_every=10**9, cache=True, seed=0)
    train(cfg, resume=False, stop_at=20)
    run_experiments(finished, [again], workers=1, progress=False)
    done = finished.done(longer, 0)
    assert done["resumed"] and done["steps"] == 40
    assert finished.evaluation(longer, 0, cell.evaluations[0]).exists()


@pytest.mark.slow
def test_pushing_starts_seen_by_several_cameras_take_turns(tmp_path: Path) -> None:
    """Start i of a many-view selection is seen by camera i mod k: collected into that camera's
    pool alone, labelled in its pixels; an evaluation's tasks take the cameras in turn too."""
    from robonet.control.tasks.push import PushScene, PushTask
    from robonet.data.object_samples import MotionSamples
    from robonet.experiments.runner import _EvalJob, _evaluate, prepare_data

    ws, views = Workspace(tmp_path), ("workspace-top", "workspace-az45-el75")
    data = Data(("sawyer",), 3, views, 4000, "push", 0.015)
    prepare_data(ws, [data], workers=2, progress=False)
    pools = [ws.pool(Data(("sawyer",), 3, (v,), 4000, "push", 0.015)) for v in views]
    assert [sorted(p.name for p in pool.glob("*.npz")) for pool in pools] == [
        ["motion_sawyer_00000.npz", "motion_sawyer_00002.npz"], ["motion_sawyer_00001.npz"]]
    selected = ws.data(data) / "motion_sawyer_00001.npz"
    assert os.path.samefile(selected, pools[1] / selected.name)
    scene = PushScene(PushTask("sawyer", 1, 4000, camera=views[1]))
    try:  # the object's pixel where that camera sees it, not where workspace-top does
        np.testing.assert_allclose(MotionSamples.load(selected).start[0], scene.object_pixel()[0], atol=1e-3)
    finally:
        scene.close()
    heldout = Evaluation("sawyer", "heldout", views, tasks=3, task="push")
    out = tmp_path / "random.json"
    _evaluate(_EvalJob(heldout, "random", None, str(out)))
    assert [e["camera"] for e in read_json(out)["episodes"]] == [views[0], views[1], views[0]]


@pytest.mark.slow
def test_pushing_cells_collect_starts_train_object_models_and_push(tmp_path: Path) -> None:
    """The same runner on pushing: real starts labelled in the simulator, object models trained
    and fine-tuned, the learned planner, the oracle and random actions on real pushing tasks."""
    import torch

    ws, exp = Workspace(tmp_path), mini_push()
    run_experiments(ws, [exp], workers=2, progress=False)
    tuned, alone = (c.training for c in exp.cells)
    pool = ws.pool(alone.data)
    assert pool.name == "push-workspace-top-step0.015-seed4000"
    assert sorted(p.name for p in pool.glob("*.npz")) == [
        "motion_sawyer_00000.npz", "motion_sawyer_00001.npz", "motion_widowx_00000.npz", "motion_widowx_00001.npz"]
    assert ws.data(tuned.data) == ws.data(alone.data)  # one selection serves both
    assert os.path.samefile(ws.data(alone.data) / "motion_widowx_00000.npz", pool / "motion_widowx_00000.npz")
    state = torch.load(ws.run(tuned, 0) / "last.pt", weights_only=False)
    assert state["model_kind"] == "object" and state["step"] == 20
    assert state["model_config"]["planner_step"] == 0.015  # the step its planner pushes at
    evaluation = exp.cells[0].evaluations[0]
    episodes = read_json(ws.evaluation(tuned, 0, evaluation))["episodes"]
    assert [e["policy"] for e in episodes] == ["learned"] * 2 and {e["robot"] for e in episodes} == {"widowx"}
    oracle = read_json(ws.baseline("oracle", evaluation.baseline))["episodes"]
    assert len(oracle) == 1 and oracle[0]["task"] == episodes[0]["task"]  # the baselines' tasks come first
    assert oracle[0]["final_distance"] < oracle[0]["initial_distance"]  # the simulator as the model pushes
    summary, detail = summarize(ws, [exp])
    rows = {r["cell"]: r for r in detail["mini-push"]["rows"]}
    assert summary["mini_push_gain"] == pytest.approx(rows["tuned"]["success"] - rows["alone"]["success"])
    assert rows["tuned"]["oracle"]["success"] == float(oracle[0]["success"])

    stamps = {p: p.stat().st_mtime_ns for p in tmp_path.rglob("*.json")}
    run_experiments(ws, [exp], workers=2, progress=False)  # finished: nothing is recomputed
    assert {p: p.stat().st_mtime_ns for p in tmp_path.rglob("*.json")} == stamps


@pytest.mark.slow
def test_the_report_puts_figures_beside_the_papers_and_draws_them(finished: Workspace, tmp_path: Path) -> None:
    text = write_report(finished, tmp_path, [mini()])["experiments.md"]
    assert (tmp_path / "experiments.md").read_text() == text
    assert "| tuned |" in text and "40%" in text and "`mini_gain`" in text
    png = tmp_path / "experiments" / "mini.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_cell_not_run_gives_no_figure(tmp_path: Path) -> None:
    ws = Workspace(tmp_path)
    summary, detail = summarize(ws, [mini()])
    assert summary == {}
    assert all(not r["complete"] for r in detail["mini"]["rows"])
    assert "not run yet" in write_report(ws, tmp_path / "docs", [mini()])["experiments.md"]
    assert not (tmp_path / "docs" / "experiments").exists()  # no chart of nothing


def test_bootstrap_errors_count_seeds_and_tasks() -> None:
    ones, zeros = np.ones((2, 10)), np.zeros((2, 10))
    assert bootstrap_difference(ones, zeros) == (1.0, 0.0)
    rng = np.random.default_rng(0)
    a = rng.random((2, 20)) < 0.6
    value, se = bootstrap_difference(a.astype(float), np.zeros((2, 20)))
    assert value == pytest.approx(a.mean())
    assert 0.5 * np.sqrt(0.24 / 40) < se < 2 * np.sqrt(0.24 / 40)  # near the binomial error of 40 episodes
    # A seed that differs from the other widens the error beyond the episodes' own.
    split = np.stack([np.ones(20), np.zeros(20)])
    assert bootstrap_difference(split, np.zeros((2, 20)))[1] > 0.3
    assert verdict(0.3, 0.1, 0.25) == "holds" and verdict(-0.3, 0.1, 0.25) == "reversed"
    assert verdict(0.1, 0.1, 0.25).startswith("not resolved") and verdict(0.3, 0.1, None) == "no paper figure"


def test_the_suite_maps_the_papers_experiments() -> None:
    assert list(EXPERIMENTS) == ["views", "kuka", "franka", "baxter", "kuka-push", "franka-push", "baxter-push",
                                 "views-push", "views-push-low"]
    keys = [c.key for e in EXPERIMENTS.values() for c in e.comparisons]
    assert len(keys) == len(set(keys))  # the two tasks' figures never share a key
    assert {"views_heldout_gain_cm", "kuka_finetune_minus_scratch", "franka_finetune_minus_scratch",
            "baxter_all_minus_single", "kuka_push_finetune_minus_scratch", "franka_push_finetune_minus_scratch",
            "baxter_push_all_minus_single", "views_push_heldout_gain_cm"} <= set(keys)
    assert {e.task for e in EXPERIMENTS.values()} == {"reach", "push"}
    for exp in EXPERIMENTS.values():
        assert len(exp.seeds) >= 2 and all(e.tasks >= 10 and e.baseline.tasks >= 10
                                           for c in exp.cells for e in c.evaluations)
        for cell in exp.cells:
            target = cell.evaluations[0].robot
            # Pretraining never sees the robot it is evaluated on; fine-tuning sees only it.
            if cell.training.init is not None:
                assert target not in cell.training.init.data.robots and cell.training.data.robots == (target,)
    kuka = EXPERIMENTS["kuka"]
    assert kuka.cells[0].training.data == kuka.cells[1].training.data  # fine-tuned and scratch: the same trajectories
    # The same count seen by many views or by the one scored as seen.
    for name in ("views", "views-push", "views-push-low"):
        many, one = (c.training.data for c in EXPERIMENTS[name].cells)
        (seen, heldout), = {c.evaluations for c in EXPERIMENTS[name].cells}
        assert many.per_robot == one.per_robot and len(many.cameras) == 5 and one.cameras == seen.cameras
        assert set(one.cameras) < set(many.cameras) and not set(heldout.cameras) & set(many.cameras)
    # The lower views are the steep ones' azimuths, 20 degrees lower.
    steep, low = ({(round(NAMED_CAMERAS[c].azimuth), round(NAMED_CAMERAS[c].elevation) - lower) for cell in
                   EXPERIMENTS[name].cells for c in {*cell.training.data.cameras, *cell.evaluations[1].cameras}
                   if c != "workspace-top"} for name, lower in (("views-push", 0), ("views-push-low", -20)))
    assert steep == low and len(steep) == 7


def test_pushing_cells_plan_with_the_shipped_object_models_step_and_cost() -> None:
    """The pushing experiments' planner is the one the shipped model's card was scored with."""
    from robonet.models.configs import ObjectMotionConfig
    from robonet.models.loading import read_state
    from robonet.models.shipped import card, pretrained_path

    planner, recorded = card("push-object")["planner"], read_state(pretrained_path("push-object"))
    for exp in (e for e in EXPERIMENTS.values() if e.task == "push"):
        for cell in exp.cells:
            for e in cell.evaluations:
                assert {"push_weight": e.push_weight, "push_path_weight": e.push_path_weight} == planner
            assert all(t.data.step == recorded["model_config"]["planner_step"] for t in cell.training.runs())
    assert ObjectMotionConfig().planner_step == recorded["model_config"]["planner_step"]


def test_specs_refuse_what_cannot_run() -> None:
    from robonet.errors import ConfigError

    reach = Evaluation("kuka", "seen", CAMS)
    push = Data(("kuka",), 2, ("workspace-top",), 4000, "push", 0.015)
    with pytest.raises(ConfigError, match="trained on push data, scored on reach"):
        Cell("c", Training("t", push, 10), (reach,))
    with pytest.raises(ConfigError, match="fine-tuned on push data from a reach run"):
        Training("t", push, 10, init=Training("r", Data(("kuka",), 2, CAMS), 10))
    with pytest.raises(ConfigError, match="unknown task 'grasp'"):
        Data(("kuka",), 2, task="grasp")
    with pytest.raises(ConfigError, match="planner step"):
        Data(("kuka",), 2, ("workspace-top",), task="push")
    with pytest.raises(ConfigError, match="at least one camera"):
        Evaluation("kuka", "seen", (), task="push")
    with pytest.raises(ConfigError, match="baseline_tasks"):
        Evaluation("kuka", "seen", ("workspace-top",), tasks=5, task="push", baseline_tasks=6)
    with pytest.raises(ConfigError, match="not reaching"):
        Evaluation("kuka", "seen", CAMS, push_weight=1.0)
    with pytest.raises(ConfigError, match="for pushing runs"):
        Training("r", Data(("kuka",), 2, CAMS), 10, step_bound=16.0)
    with pytest.raises(ConfigError, match="keeps the model's step bound"):
        Training("t", push, 10, init=Training("p", push, 10), step_bound=16.0)


def test_experiment_commands_refuse_bad_input_in_one_line(tmp_path: Path, capsys) -> None:
    assert main(["experiment", "run", "nosuch", "--root", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "unknown experiment nosuch" in err and "views" in err
    assert main(["experiment", "run", "views", "--seeds", "a,b", "--root", str(tmp_path)]) == 2
    assert "--seeds" in capsys.readouterr().err
    assert main(["experiment", "report", "--root", str(tmp_path / "typo"), "--docs", str(tmp_path / "d")]) == 2
    assert "typo: no experiments here" in capsys.readouterr().err and not (tmp_path / "d").exists()
    assert main(["experiment", "list", "--root", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "kuka:" in out and "trained 0/2 seeds" in out
    assert main(["experiment", "report", "--root", str(tmp_path), "--docs", str(tmp_path / "docs")]) == 0
    assert capsys.readouterr().out.count("not finished yet") == len(EXPERIMENTS)
    for task, report in (("reach", "experiments.md"), ("push", "experiments-push.md")):  # every cell and view
        views = sum(len(c.evaluations) for e in EXPERIMENTS.values() if e.task == task for c in e.cells)
        assert (tmp_path / "docs" / report).read_text().count("not run yet") == views > 10
    # A report of pushing experiments leaves the reaching report as it is: each holds one task.
    (tmp_path / "docs" / "experiments.md").unlink()
    assert main(["experiment", "report", "kuka-push", "--root", str(tmp_path), "--docs", str(tmp_path / "docs")]) == 0
    out = capsys.readouterr().out
    assert "Pushing: the same for the Franka" in out and "Viewpoints: many cameras against one (pushing;" in out
    assert "trajectories filmed by" not in out  # its task's report, whole, and not the reaching one
    assert not (tmp_path / "docs" / "experiments.md").exists()
    assert main(["experiment", "report", "grasp", "--root", str(tmp_path), "--docs", str(tmp_path / "docs")]) == 2
    assert "unknown experiment grasp" in capsys.readouterr().err
