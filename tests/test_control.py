"""Visual MPC in the simulated lab: the simulator oracle, pushing episodes and ``robonet bench push``."""

from __future__ import annotations

import importlib.util
import json
import os

import numpy as np
import pytest
import torch

pytest.importorskip("robonet.sim.env")  # through robonet.sim, so that MUJOCO_GL is set first
if importlib.util.find_spec("robosuite") is None:  # its model files, not its code
    pytest.skip("needs: pip install --no-deps robosuite==1.5.2", allow_module_level=True)

from robonet.cli import main  # noqa: E402
from robonet.control.episode import run_episode  # noqa: E402
from robonet.control.execute import step_autograsp  # noqa: E402
from robonet.control.footprints import CommandedFootprints  # noqa: E402
from robonet.control.learned import LearnedPredictor  # noqa: E402
from robonet.control.oracle import SimOracle  # noqa: E402
from robonet.control.policies.base import Observation  # noqa: E402
from robonet.control.policies.push import PixelPlanner, PushPolicySpec  # noqa: E402
from robonet.control.push_benchmark import push_episode  # noqa: E402
from robonet.control.push_config import push_planner  # noqa: E402
from robonet.control.tasks.push import PushScene, PushTask  # noqa: E402
from robonet.errors import ConfigError  # noqa: E402
from robonet.models import build  # noqa: E402
from robonet.planning import expected_pixels, point_maps  # noqa: E402

EASY = PushTask("panda", 0)  # the object lies in reach; the oracle planner moves it in a few pushes


def test_task_geometry_is_seeded_and_in_the_workspace():
    a, b = PushScene(EASY), PushScene(EASY)
    np.testing.assert_array_equal(a.goal, b.goal)
    assert a.camera_name == b.camera_name
    assert a.distance() == pytest.approx(EASY.goal_distance, abs=1e-6)
    low, high = a.robot.bounds.low[:2], a.robot.bounds.high[:2]
    assert np.all(a.goal[:2] > low) and np.all(a.goal[:2] < high)
    h, w = a.plan_size
    for rc in (a.object_pixel()[0], a.goal_pixel()[0]):
        assert 0 <= rc[0] < h and 0 <= rc[1] < w


def test_a_task_starts_with_the_object_in_view_of_its_camera():
    """panda-01 from workspace-close first draws a start with the hand in front of the object:
    the designated pixel would lie on the arm. The task draws again; the data may keep it."""
    hidden = PushScene(PushTask("panda", 1, camera="workspace-close", visible_start=False))
    shown = PushScene(PushTask("panda", 1, camera="workspace-close"))
    try:
        assert not hidden.object_visible()
        assert shown.object_visible()
        # what the files record: the object's centre hidden from the task's camera
        assert not hidden.robot.annotations()["env/object_visible"][0, 0]
        assert shown.robot.annotations()["env/object_visible"][0, 0]
        # the same scene, only the tool's start drawn again; each goal the task's distance away
        assert shown.robot.sample.objects == hidden.robot.sample.objects
        assert shown.distance() == pytest.approx(0.12) and hidden.distance() == pytest.approx(0.12)
    finally:
        hidden.close()
        shown.close()


def test_oracle_predicts_what_then_happens_and_restores_the_state():
    scene = PushScene(EASY)
    oracle = SimOracle(scene.robot, [scene.body], scene.matrix, scene.plan_size)
    before = scene.robot.get_state()
    rng = np.random.default_rng(0)
    actions = torch.from_numpy(rng.normal(0, 0.03, (5, 4, 4)) * [1, 1, 1, 0])
    actions[:, :, 2] = -0.06  # down to the table, where contacts make the physics hard to repeat
    rollout = oracle.predict(None, None, actions)
    np.testing.assert_array_equal(scene.robot.get_state().physics, before.physics)
    mass = rollout.maps.sum(dim=(-2, -1))
    torch.testing.assert_close(mass, torch.ones_like(mass))
    torch.testing.assert_close(expected_pixels(rollout.maps[2, 3]), torch.from_numpy(rollout.pixels[2, 3]).float(),
                               atol=1e-4, rtol=0)
    for k in range(4):  # executing sequence 2 for real gives exactly its predicted track
        step_autograsp(scene.robot, actions[2, k].numpy(), k)
        np.testing.assert_allclose(scene.object_pixel(), rollout.pixels[2, k], atol=1e-9)


def test_a_noisy_oracle_simulates_the_object_moved_once_a_decision_and_restores_the_truth():
    """With PoseNoise the oracle's rollouts start where the object truly is (the shift is taken
    back off), but the pushes run from a moved and turned object: tracks that touch it differ
    from the exact oracle's; the draw holds within a decision (the planner's iterations), a new
    one comes with the next step, and the scene is left as it was."""
    from robonet.control.oracle import PoseNoise

    scene = PushScene(EASY)
    try:
        exact = SimOracle(scene.robot, [scene.body], scene.matrix, scene.plan_size)
        noisy = SimOracle(scene.robot, [scene.body], scene.matrix, scene.plan_size, PoseNoise(0.004, 0.3),
                          np.random.default_rng(0))
        before, start = scene.robot.get_state(), scene.object_pixel()
        # Straight through the object, low: every sequence pushes it.
        towards = scene.object_position()[:2] - scene.robot.commanded_pose[:2]
        step = np.r_[towards / np.linalg.norm(towards) * 0.02, -0.08, 0.0]
        actions = torch.from_numpy(np.tile(step, (3, 6, 1)))
        truth, first, again = (o.predict(None, None, actions).pixels for o in (exact, noisy, noisy))
        np.testing.assert_array_equal(scene.robot.get_state().physics, before.physics)
        assert np.abs(truth[:, -1] - start).max() > 1.0  # the exact pushes move it
        np.testing.assert_allclose(first, again)  # one draw per decision
        assert np.abs(first[:, -1] - truth[:, -1]).max() > 0.1
        still = noisy.predict(None, None, torch.zeros(2, 3, 4)).pixels  # the same draw, the object left alone
        np.testing.assert_allclose(still[:, :, 0], np.broadcast_to(start, (2, 3, 2)), atol=0.05)
        held = SimOracle(scene.robot, [scene.body], scene.matrix, scene.plan_size, PoseNoise(0.004, 0.3, fixed=True),
                         np.random.default_rng(0))
        np.testing.assert_allclose(held.predict(None, None, actions).pixels, first)  # the same first draw
        step_autograsp(scene.robot, np.zeros(4), 0)  # time moves on: the next decision draws again...
        assert np.abs(noisy.predict(None, None, actions).pixels - first).max() > 0.1
        # ... unless the draw is the episode's: the scene barely moved, so neither do its predictions
        np.testing.assert_allclose(held.predict(None, None, actions).pixels, first, atol=0.05)
        with pytest.raises(ValueError, match=">= 0"):
            PoseNoise(-0.001)
        with pytest.raises(ConfigError, match="oracle_noise_mm"):
            PushPolicySpec("learned", ckpt="x.pt", oracle_noise_mm=1.0)
        with pytest.raises(ConfigError, match="give it one"):
            PushPolicySpec("oracle", oracle_noise_fixed=True)
        with pytest.raises(ConfigError, match="--oracle-noise-deg: only the oracle uses it"):
            from robonet.control.push_config import ControlBenchConfig

            ControlBenchConfig(policies=("random",), oracle_noise_deg=5.0).specs()
    finally:
        scene.close()


@pytest.mark.slow
def test_oracle_mpc_pushes_the_object_closer_than_random(tmp_path):
    planner = push_planner(samples=30, horizon=6, iterations=2)
    oracle = push_episode(EASY, PushPolicySpec("oracle", planner), steps=10, gif=tmp_path / "oracle.gif")
    random = push_episode(EASY, PushPolicySpec("random"), steps=10)
    assert oracle.initial_distance == pytest.approx(random.initial_distance)
    assert oracle.final_distance < oracle.initial_distance - 0.04
    assert oracle.final_distance < random.final_distance - 0.03
    assert (tmp_path / "oracle.gif").stat().st_size > 0


@pytest.mark.parametrize("weight", ["push_weight", "push_path_weight"])
def test_the_push_point_weights_weigh_every_planner_on_a_real_scene(weight):
    """Both planners read the tool's footprints for the push-point costs: where no plan reaches
    the object, the oracle's first choice on a real scene ends nearer the push point (with the
    push weight), or keeps nearer it over the plan's steps (with the path weight), than without.
    The weights are refused where nothing plans."""
    from robonet.control.push_config import ControlBenchConfig

    specs = ControlBenchConfig(policies=("random", "oracle", "learned"), ckpt="x.pt", **{weight: 1.0}).specs()
    assert [getattr(s, weight) for s in specs] == [0.0, 1.0, 1.0]
    flag = "--" + weight.replace("_", "-")
    with pytest.raises(ConfigError, match=f"{flag}: only a planner uses it"):
        ControlBenchConfig(policies=("random",), **{weight: 1.0}).specs()
    with pytest.raises(ConfigError, match=">= 0"):
        ControlBenchConfig(**{weight: -1.0}).specs()
    with pytest.raises(ConfigError, match=weight):
        PushPolicySpec("random", **{weight: 1.0})

    from robonet.planning import push_point_distances

    def first_plan_distances(value: float) -> torch.Tensor:
        scene = PushScene(EASY)
        try:
            # Short steps, so that no plan reaches the object 8 cm away and the distance alone is flat.
            agent = PushPolicySpec("oracle", push_planner(samples=12, horizon=3, iterations=2, step=0.015),
                                   **{weight: value}).build(scene)
            frames, actions, states = scene.start()
            choice = agent.act(Observation(frames, actions, 1, scene, scene.rng, states))
            points = CommandedFootprints(scene, 1)(actions, choice.plan[None])
            track = point_maps(torch.from_numpy(choice.track[None]).float(), scene.plan_size)
            return push_point_distances(track, agent.mpc.goals, points)[0]
        finally:
            scene.close()

    measure = (lambda d: float(d[-1])) if weight == "push_weight" else (lambda d: float(d.mean()))
    assert measure(first_plan_distances(1.0)) < measure(first_plan_distances(0.0))


def test_learned_planner_carries_the_pixel_by_predicted_transport():
    torch.manual_seed(0)
    scene = PushScene(EASY)
    agent = PixelPlanner(scene, LearnedPredictor(build("tiny")), push_planner(samples=8, horizon=3, iterations=1),
                         context=2)
    frame = scene.policy_frame(scene.frame())
    assert frame.shape == (3, *scene.plan_size) and 0 <= float(frame.min()) <= float(frame.max()) <= 1
    choice = agent.act(Observation([frame, frame], [np.zeros(5)], 1, scene, scene.rng))
    assert choice.action.shape == (4,)
    assert np.all(np.abs(choice.action) <= [0.06, 0.06, 0.08, 1e-12])
    assert choice.track.shape == (3, 1, 2)
    np.testing.assert_allclose(choice.belief, scene.object_pixel(), atol=1e-4)
    assert float(agent.maps.sum()) == pytest.approx(1.0, abs=1e-3)


def test_an_ensemble_scores_a_plan_by_its_models_mean_cost_or_charges_for_their_disagreement():
    """Averaged maps make the designated-pixel cost the members' mean: a plan is cheap only if
    every model predicts that it works. With a disagreement weight the spread of their costs is
    added."""
    import dataclasses

    from robonet.control.learned import EnsemblePredictor, load_predictor
    from robonet.errors import ConfigError
    from robonet.models.configs import get_config
    from robonet.models.exceptions import ModelError
    from robonet.models.shipped import weights_dir
    from robonet.planning import PixelMPC, PlannerConfig, disagreement_cost, pixel_distance_cost

    members = [load_predictor(weights_dir() / "push-base.pt", "fp32") for _ in range(2)]
    torch.manual_seed(1)
    with torch.no_grad():  # a second model that moves pixels otherwise
        for param in members[1].model.parameters():
            param.add_(torch.randn_like(param) * 0.2 * param.std().nan_to_num())
    ensemble = EnsemblePredictor(members)
    assert ensemble.context_frames == 2 and ensemble.image_size == (48, 64)
    torch.manual_seed(2)
    frames, actions, future = torch.rand(1, 2, 3, 48, 64), torch.randn(1, 1, 4), torch.randn(5, 3, 4) * 2
    maps = point_maps(torch.tensor([[20.0, 30.0]]), (48, 64))[None]
    goals = torch.tensor([[10.0, 50.0]])
    costs = [pixel_distance_cost(m.predict(frames, actions, future, maps).maps, goals) for m in members]
    assert not torch.allclose(costs[0], costs[1])  # the two models disagree somewhere
    mixed = ensemble.predict(frames, actions, future, maps)
    torch.testing.assert_close(pixel_distance_cost(mixed.maps, goals), (costs[0] + costs[1]) / 2, rtol=1e-4,
                               atol=1e-3)

    # Charging for disagreement: the members' own maps come back, and the planner's cost of its
    # chosen plan is their mean plus one standard deviation (|a - b| / 2 for two).
    assert mixed.member_maps.shape == (2, *mixed.maps.shape)
    spread = disagreement_cost(mixed.member_maps, goals, weight=1.0)
    torch.testing.assert_close(spread, (costs[0] + costs[1]) / 2 + (costs[0] - costs[1]).abs() / 2, rtol=1e-4,
                               atol=1e-3)
    mpc = PixelMPC(ensemble, goals, PlannerConfig(samples=6, horizon=3, iterations=1), disagreement=1.0)
    decision = mpc.act(frames[0], actions[0], maps[0])
    chosen = ensemble.predict(frames, actions, torch.from_numpy(decision.plan.actions[None]).float(), maps)
    assert decision.plan.cost == pytest.approx(float(disagreement_cost(chosen.member_maps, goals, 1.0)[0]), rel=1e-3)
    assert decision.plan.cost > float(pixel_distance_cost(chosen.maps, goals)[0])
    with pytest.raises(ConfigError, match="ensemble"):
        PixelMPC(members[0], goals, PlannerConfig(samples=6, horizon=3, iterations=1), disagreement=1.0).act(
            frames[0], actions[0], maps[0])
    with pytest.raises(ConfigError, match="ensemble"):
        PushPolicySpec("learned", ckpt=str(weights_dir() / "push-base.pt"), disagreement=1.0)
    with pytest.raises(ModelError, match="context frames"):
        longer = dataclasses.replace(get_config("tiny"), context_frames=3)
        EnsemblePredictor([members[0], LearnedPredictor(build(longer))])


def _made_loud(model, inputs) -> None:
    """An untrained model made to depend on some inputs, so that the plumbing shows: each
    (conv, channels) of ``inputs`` weighted 100x, and the flow heads, zero at init (the maps
    would never move), given small random weights."""
    with torch.no_grad():
        for conv, channels in inputs:
            conv.weight[:, channels] *= 100
        for weight in model.flow_heads.parameters():
            weight.normal_(0.0, 0.05)


def _decision(choice) -> np.ndarray:
    """A plan's first action and the designated pixel's predicted track: another input may
    leave the best of a few samples the best, but not what the model predicts for it."""
    return np.concatenate([choice.action.ravel(), choice.track.ravel()])


def test_a_planner_with_a_state_reading_model_plans_from_the_states_the_episode_reports():
    """The robot's proprioception reaches a model conditioned on states: the episode reports
    one state per frame, the plan depends on them, and a model that needs them says so."""
    from robonet.models.configs import get_config
    from robonet.models.exceptions import ModelError

    torch.manual_seed(0)
    model = build(get_config("tiny").replace(use_state=True))
    # Untrained, the states barely reach the maps (in some scenes not at all). The tiled state
    # comes last in each encoder input.
    _made_loud(model, [(conv, slice(-5, None)) for conv in model.enc_convs])
    predictor = LearnedPredictor(model, "fp32")
    scene = PushScene(EASY)
    try:
        frames, actions, states = scene.start()
        assert len(states) == len(frames) == 2
        np.testing.assert_allclose(states[-1], scene.robot.state())
        config = push_planner(samples=8, horizon=3, iterations=1)

        def plan(reported: list[np.ndarray]) -> np.ndarray:
            agent = PixelPlanner(scene, predictor, config, context=2)
            return _decision(agent.act(Observation(frames, actions, 1, scene, scene.rng, reported)))

        np.testing.assert_array_equal(plan(states), plan(states))  # the planner's seed, not chance
        assert not np.allclose(plan(states), plan([s + [0.3, -0.3, 0.3, 0, 0] for s in states]))
        with pytest.raises(ModelError, match="needs states"):
            plan([])
        result = run_episode(scene, PixelPlanner(scene, predictor, config, context=2), steps=2)
        assert result.steps == 2 and np.isfinite(result.final_distance)
    finally:
        scene.close()


def test_a_planner_gives_a_footprint_reading_model_the_command_it_will_execute():
    """The footprint the planner computes for a plan's first step is the one the next context
    holds once that step is executed; a model that reads footprints plans from them, and one
    given none says so."""
    from robonet.control.footprints import CommandedFootprints
    from robonet.models.configs import get_config
    from robonet.models.exceptions import ModelError

    torch.manual_seed(0)
    model = build(get_config("tiny").replace(tool_points=True))
    # Untrained, the blobs (beside the frame's 3 channels) barely reach the maps.
    _made_loud(model, [(model.enc_convs[0], slice(3, 5))])
    predictor = LearnedPredictor(model, "fp32")
    scene = PushScene(EASY)
    try:
        frames, actions, states = scene.start()
        obs = Observation(frames, actions, 1, scene, scene.rng, states)
        footprints = CommandedFootprints(scene, context=2)
        config = push_planner(samples=8, horizon=3, iterations=1)
        choice = PixelPlanner(scene, predictor, config, context=2, footprints=footprints).act(obs)
        planned = footprints(obs.actions, choice.action[None, None, :4])  # (1, 2 context + 1, 4)
        assert planned.shape == (1, 3, 4)
        obs.record(scene.step(choice.action, 1), scene.observe(), scene.robot.state())
        now = footprints(obs.actions, np.zeros((1, 1, 4)))[0]
        torch.testing.assert_close(now[1], planned[0, 2], rtol=0, atol=1e-4)
        torch.testing.assert_close(now[0], planned[0, 1], rtol=0, atol=1e-4)

        def plan(points) -> np.ndarray:
            return _decision(PixelPlanner(scene, predictor, config, context=2, footprints=points).act(obs))

        np.testing.assert_array_equal(plan(footprints), plan(footprints))  # the planner's seed, not chance
        elsewhere = lambda executed, sequences: footprints(executed, sequences) + torch.tensor([6.0, -6.0, 0.0, 0.0])  # noqa: E731
        assert not np.allclose(plan(footprints), plan(elsewhere))
        with pytest.raises(ModelError, match="needs tool_points"):
            plan(None)
    finally:
        scene.close()


def test_footprint_headings_are_where_the_fingers_lie_in_the_frame():
    """The fourth footprint column is the image direction of the tool's yaw axis, computed from
    the command: it matches the simulated tool's own yaw seen through the camera, holds
    without a yaw action and turns with one."""
    from robonet.control.footprints import CommandedFootprints
    from robonet.projection import pixel_rc

    scene = PushScene(EASY)
    try:
        frames, actions, states = scene.start()
        footprints = CommandedFootprints(scene, context=1)
        turn = np.zeros((2, 1, 4))
        turn[1, 0, 3] = 0.3  # radians of yaw
        points = footprints(actions, turn).numpy()
        heading = points[0, 0, 3]
        robot = scene.robot
        yaw = robot.tool_pose()[3]
        tip = robot.tool_pose()[:3] + 0.05 * np.array([np.cos(yaw), np.sin(yaw), 0.0])
        seen = np.diff(pixel_rc(scene.matrix, np.stack([robot.tool_pose()[:3], tip])), axis=0)[0]
        assert abs(np.angle(np.exp(1j * (heading - np.arctan2(seen[1], seen[0]))))) < 0.1
        np.testing.assert_allclose(points[0, 1, 3], heading, atol=0.05)  # no yaw action: held
        # The camera looks down on the table, mirrored or not: a turn of 0.3 turns the image direction by as much.
        assert 0.2 < abs(np.angle(np.exp(1j * (points[1, 1, 3] - heading)))) < 0.4
    finally:
        scene.close()


def test_tracked_planner_rereads_the_pixel_the_propagating_one_keeps_its_belief():
    scene = PushScene(EASY)
    frame = scene.policy_frame(scene.frame())
    elsewhere = point_maps(torch.tensor([[2.0, 3.0]]), scene.plan_size)
    beliefs = {}
    for tracked in (False, True):
        agent = PixelPlanner(scene, LearnedPredictor(build("tiny")), push_planner(samples=4, horizon=2, iterations=1),
                             context=2, tracked=tracked)
        agent.maps = elsewhere.clone()  # as if the model had carried the pixel away from the object
        beliefs[tracked] = agent.act(Observation([frame, frame], [np.zeros(5)], 1, scene, scene.rng)).belief
    np.testing.assert_allclose(beliefs[False], [[2.0, 3.0]], atol=1e-4)
    np.testing.assert_allclose(beliefs[True], scene.object_pixel(), atol=1e-4)


def test_bench_control_cli_writes_table_json_and_gifs(tmp_path, capsys):
    out = tmp_path / "bench"
    assert main(["bench", "push", "--policies", "random,oracle", "--robots", "widowx", "--tasks", "2",
                 "--steps", "2", "--oracle-samples", "4", "--horizon", "2", "--iterations", "1",
                 "--workers", "1", "--out", str(out)]) == 0
    report = json.loads((out / "control.json").read_text())
    assert set(report["policies"]) == {"random", "oracle"}
    assert report["policies"]["oracle"]["tasks"] == 2
    assert len(list((out / "gifs").glob("*.gif"))) == 4
    assert "oracle" in capsys.readouterr().out
    assert main(["bench", "push", "--policies", "learned", "--out", str(out)]) == 2
    assert main(["bench", "push", "--policies", "learned-tracked", "--out", str(out)]) == 2
    assert main(["bench", "push", "--policies", "oracel", "--out", str(out)]) == 2
    assert "unknown oracel" in capsys.readouterr().err
    # Nothing to run is refused, not reported as a success rate of nan.
    assert main(["bench", "push", "--policies", "random", "--tasks", "0", "--radius", "nan", "--out", str(out)]) == 2
    assert "--tasks 0, --radius nan: must be positive" in capsys.readouterr().err
    assert main(["bench", "reach", "--tasks", "0"]) == 2
    assert "at least one per robot" in capsys.readouterr().err
    assert main(["bench", "reach", "--steps", "0"]) == 2
    assert "steps 0: must be positive" in capsys.readouterr().err


def test_push_data_is_recorded_from_task_starts_and_resumes(tmp_path):
    import h5py

    from robonet.control.push_data import collect_push_data
    from robonet.control.tasks.push import MIN_ELEVATION
    from robonet.format import read
    from robonet.sim.cameras import NAMED_CAMERAS

    paths = collect_push_data(tmp_path, ["panda"], 3, steps=6, workers=1, progress=False)
    moved = []
    for path in paths:
        traj = read(path)
        assert traj.actions.shape == (6, 4) and traj.images[0].shape == (7, 96, 128, 3)
        assert traj.metadata["policy_desc"].startswith("push_exploration(")
        assert NAMED_CAMERAS[traj.metadata["camera_configuration"]].elevation >= MIN_ELEVATION
        with h5py.File(path) as f:  # the recorder's own simulator annotations
            poses = f["env/object_poses"][:, 0, :2]
            gap = np.linalg.norm(f["env/eef_pose"][0, :2] - poses[0])
        moved.append(float(np.linalg.norm(poses[-1] - poses[0])))
        assert gap < 0.12  # the task's start: the tool about 8 cm from the object
    stamps = [os.stat(p).st_mtime_ns for p in paths]
    assert collect_push_data(tmp_path, ["panda"], 3, steps=6, workers=1, progress=False) == paths
    assert [os.stat(p).st_mtime_ns for p in paths] == stamps  # kept, not rewritten
    assert max(moved) > 0.005, moved  # pushes reach the object
    fixed = collect_push_data(tmp_path / "one-camera", ["panda"], 2, steps=2, workers=1, progress=False,
                              cameras=("sim055",))
    assert [read(p).metadata["camera_configuration"] for p in fixed] == ["sim055", "sim055"]


def test_planner_data_records_the_benchmarks_own_episodes(tmp_path):
    """The learned planner's episodes as training data: each file is the episode the pushing
    benchmark would run on that task (same actions, same final object position), stored as an
    ordinary trajectory, and a rerun keeps what is there."""
    import h5py

    from robonet.control.push_data import PLANNER_DATA_SEED, collect_planner_data
    from robonet.format import read
    from robonet.models.shipped import weights_dir

    spec = PushPolicySpec("learned-tracked", push_planner(samples=6, horizon=2, iterations=1),
                          str(weights_dir() / "push-base.pt"))
    paths = collect_planner_data(tmp_path, ["panda"], 2, spec, steps=4, camera="workspace-close", workers=1,
                                 progress=False)
    assert [os.path.basename(p) for p in paths] == ["plan_panda_traj00000.hdf5", "plan_panda_traj00001.hdf5"]
    for i, path in enumerate(paths):
        traj = read(path)
        assert traj.actions.shape == (4, 4) and traj.images[0].shape == (5, 96, 128, 3)
        assert traj.metadata["policy_desc"].startswith("learned-tracked_planner(ckpt=push-base.pt,method=cem,")
        assert traj.metadata["camera_configuration"] == "workspace-close"
        np.testing.assert_array_equal(traj.actions[0], 0.0)  # the still step every task starts with
        assert np.abs(traj.actions[1:, :3]).max() > 0.005  # then the planner's pushes
        scene = PushScene(PushTask("panda", i, PLANNER_DATA_SEED, camera="workspace-close"))
        try:
            run_episode(scene, spec.build(scene), steps=3)
            with h5py.File(path) as f:
                np.testing.assert_allclose(f["env/object_poses"][-1, 0, :3], scene.object_position(), atol=1e-7)
            np.testing.assert_allclose(traj.states[-1], scene.robot.state(), atol=1e-7)
        finally:
            scene.close()
    stamps = [os.stat(p).st_mtime_ns for p in paths]
    assert collect_planner_data(tmp_path, ["panda"], 2, spec, steps=4, camera="workspace-close", workers=1,
                                progress=False) == paths
    assert [os.stat(p).st_mtime_ns for p in paths] == stamps


def test_open_loop_planner_data_runs_each_plan_it_ranked_first(tmp_path):
    """With open_loop=k the recording plans every k steps and runs that plan's first k actions
    unchanged: the file's first pushes are the very sequence the planner chose from the task's
    first frames, and a second plan follows."""
    from robonet.control.push_data import PLANNER_DATA_SEED, collect_planner_data
    from robonet.format import read
    from robonet.models.shipped import weights_dir

    spec = PushPolicySpec("learned-tracked", push_planner(samples=6, horizon=3, iterations=1),
                          str(weights_dir() / "push-base.pt"))
    with pytest.raises(ConfigError, match="horizon 3"):
        collect_planner_data(tmp_path, ["panda"], 1, spec, steps=6, workers=1, progress=False, open_loop=4)
    (path,) = collect_planner_data(tmp_path, ["panda"], 1, spec, steps=6, camera="workspace-close", workers=1,
                                   progress=False, open_loop=3)
    traj = read(path)
    assert traj.metadata["policy_desc"].endswith(",open_loop=3)+autograsp")
    scene = PushScene(PushTask("panda", 0, PLANNER_DATA_SEED, camera="workspace-close"))
    try:
        frames, actions, states = scene.start()
        planner = spec.build(scene)
        choice = planner.act(Observation(frames, actions, 1, scene, scene.rng, states), executed=3)
    finally:
        scene.close()
    assert choice.plan.shape == (3, 4)
    executed = traj.actions[1:4, :4]
    np.testing.assert_allclose(executed[:, [0, 1, 3]], choice.plan[:, [0, 1, 3]], atol=1e-6)
    # The height as far as the robot's bounds let it go (push-base's plans climb).
    np.testing.assert_array_less(np.abs(executed[:, 2]) - 1e-6, np.abs(choice.plan[:, 2]))
    assert np.all(np.sign(executed[:, 2]) == np.sign(choice.plan[:, 2]))
    assert not np.allclose(traj.actions[4:, :4], choice.plan[:2])  # the second plan, from where the first left off


def test_candidate_data_records_the_oracles_samples_from_one_start(tmp_path):
    """The planner's candidates as training data: each file is one sequence the oracle's CEM
    sampled at the task's first decision, run from the task's start, and the object ends
    where the oracle's own rollout of that sequence put it."""
    import h5py

    from robonet.control.candidates import first_decision
    from robonet.control.push_data import CANDIDATE_DATA_SEED, collect_candidate_data
    from robonet.format import read
    from robonet.projection import pixel_rc

    planner = push_planner(samples=4, horizon=3, iterations=2)
    with pytest.raises(ConfigError, match="keep must lie in"):
        collect_candidate_data(tmp_path, ["panda"], 1, keep=9, planner=planner, workers=1, progress=False)
    paths = collect_candidate_data(tmp_path, ["panda"], 1, keep=3, planner=planner, camera="workspace-close",
                                   workers=1, progress=False)
    assert [os.path.basename(p) for p in paths] == [f"cand_panda_traj00000_{k:03d}.hdf5" for k in range(3)]
    scene = PushScene(PushTask("panda", 0, CANDIDATE_DATA_SEED, camera="workspace-close"))
    try:
        _, candidates = first_decision(scene, planner)
        matrix = scene.matrix
    finally:
        scene.close()
    assert candidates.sequences.shape == (8, 3, 4) and candidates.batches == [4, 4]
    assert candidates.pixels.shape == (8, 3, 1, 2) and candidates.costs.shape == (8,)
    samples, first_states = set(), []
    for path in paths:
        traj = read(path)
        assert traj.actions.shape == (4, 4) and traj.metadata["policy_desc"].startswith("oracle_candidate(method=cem,")
        # Which sample it is: the one whose first step it took (x and y; the height may meet the bounds).
        k = int(np.argmin(np.abs(candidates.sequences[:, 0, :2] - traj.actions[1, :2]).sum(-1)))
        samples.add(k)
        np.testing.assert_array_equal(traj.actions[0], 0.0)  # the still step every task starts with
        np.testing.assert_allclose(traj.actions[1:, :2], candidates.sequences[k][:, :2], atol=1e-6)
        with h5py.File(path) as f:
            final = f["env/object_poses"][-1, 0, :3]
        np.testing.assert_allclose(pixel_rc(matrix, final[None])[0], candidates.pixels[k, -1, 0], atol=0.05)
        first_states.append(traj.states[0])
    assert len(samples) == 3  # three different samples
    for state in first_states[1:]:
        np.testing.assert_allclose(state, first_states[0], atol=1e-9)  # all from the same start
    stamps = [os.stat(p).st_mtime_ns for p in paths]
    assert collect_candidate_data(tmp_path, ["panda"], 1, keep=3, planner=planner, camera="workspace-close",
                                  workers=1, progress=False) == paths
    assert [os.stat(p).st_mtime_ns for p in paths] == stamps


def test_exploration_segments_push_the_object_leave_it_or_pass_beside_it():
    """A push segment closes on the object; a leaving one opens the gap (v3's counter-examples
    to 'an object near a moving tool moves with it'); a grazing one passes close beside it,
    nearer than a leaving one comes and not through its centre as a push does."""
    from robonet.collect import RecordConfig, record
    from robonet.control.push_data import PushExploration

    def gap(scene: PushScene) -> float:
        """From the tool to the object's footprint (a circle round its centre: a lying capsule
        is long, and a push stops short of its centre)."""
        tool = scene.robot.data.xpos[int(scene.robot.scene.tool_body)]
        centre = float(np.linalg.norm(tool[:2] - scene.object_position()[:2]))
        return centre - scene.object_half_width()

    class Watched(PushExploration):  # the gap before each action
        def act(self, obs):
            gaps.append(gap(self.scene))
            return super().act(obs)

    change, closest = {}, {}  # the tool-object gap's mean change and closest approach over 4 steps, 8 starts
    for kind, (push_p, leave_p, graze_p) in {"push": (1, 0, 0), "leave": (0, 1, 0), "graze": (0, 0, 1)}.items():
        changes, nearest = [], []
        for i in range(8):
            scene = PushScene(PushTask("panda", i, seed=1000))
            try:
                gaps = []
                policy = Watched(scene, push_p=push_p, leave_p=leave_p, graze_p=graze_p, switch_p=0.0)
                record(scene.robot, policy, np.random.default_rng(i), RecordConfig(4), reset_robot=False)
                gaps.append(gap(scene))
                changes.append(gaps[-1] - gaps[0])
                nearest.append(min(gaps))
            finally:
                scene.close()
        change[kind], closest[kind] = float(np.mean(changes)), float(np.mean(nearest))
    # A push closes on the object until it touches (then drives it on, so its gap need not shrink
    # further); a leaving segment opens the gap.
    assert closest["push"] < 0.01 and change["leave"] > 0.02, (closest, change)
    assert closest["push"] + 0.01 < closest["graze"] < closest["leave"] - 0.01, closest


def test_exploration_shares_out_of_range_are_refused_before_anything_is_recorded(tmp_path):
    from robonet.control.push_data import collect_push_data
    from robonet.errors import ConfigError

    for shares in ({"push_p": 0.5, "leave_p": 0.3, "graze_p": 0.3}, {"graze_p": -0.1}):
        with pytest.raises(ConfigError, match="sum to at most 1") as error:
            collect_push_data(tmp_path / "data", ["panda"], 2, progress=False, **shares)
        assert all(f"{k}={v:g}" in str(error.value) for k, v in shares.items())
    assert not (tmp_path / "data").exists()


def _assert_frames_workspace(scene: PushScene) -> None:
    """Every corner of the robot's pushing workspace, at table height, is inside the 48x64 frame."""
    from robonet.projection import pixel_rc

    low, high = scene.robot.bounds.low, scene.robot.bounds.high
    corners = np.array([[x, y, low[2]] for x in (low[0], high[0]) for y in (low[1], high[1])])
    rc = pixel_rc(scene.matrix, corners)
    assert np.all(rc >= 0) and np.all(rc < [48, 64]), (scene.name, scene.camera_name, rc)


def test_the_overhead_camera_keeps_heights_from_looking_like_nearness():
    """Seen from workspace-close, a hand 10 cm above the table lands in the image where the
    table is ~8 cm further on, so an arm passing an object that far away overlaps it; seen
    from workspace-top, under 3 cm. workspace-top still frames each robot's whole pushing
    workspace, and a 12 cm push spans more pixels than from workspace-close."""
    from robonet.projection import pixel_rc

    for robot in ("sawyer", "panda", "widowx"):
        scenes = {cam: PushScene(PushTask(robot, 0, camera=cam)) for cam in ("workspace-close", "workspace-top")}
        offsets = {}
        for cam, scene in scenes.items():
            obj = scene.object_position()
            along = pixel_rc(scene.matrix, np.array([obj, obj + [0.01, 0, 0], obj + [0, 0.01, 0], obj + [0, 0, 0.1]]))
            per_cm = np.stack([along[1] - along[0], along[2] - along[0]], axis=1)  # pixels per cm on the table
            offsets[cam] = np.linalg.norm(np.linalg.solve(per_cm, along[3] - along[0]))  # the rise, in table cm
        assert offsets["workspace-close"] > 6 and offsets["workspace-top"] < 3, (robot, offsets)
        top, close = scenes["workspace-top"], scenes["workspace-close"]
        _assert_frames_workspace(top)
        push = [np.linalg.norm(s.goal_pixel() - s.object_pixel()) for s in (top, close)]
        assert push[0] > push[1], (robot, push)
        for scene in scenes.values():
            scene.close()


def test_the_close_camera_frames_every_robots_workspace_with_more_pixels():
    """workspace-close is placed, not drawn: tasks and collections never pick it by chance.
    It sees each robot's whole pushing workspace, and a task's 12 cm push spans at least
    8 px at 48x64, about twice what sim055 (the earlier training camera) gives."""
    from robonet.sim.cameras import DRAWN_CAMERAS, NAMED_CAMERAS, PLACED_CAMERAS
    from robonet.sim.randomize import SceneRandomization

    assert set(PLACED_CAMERAS) <= set(NAMED_CAMERAS) and not set(PLACED_CAMERAS) & set(DRAWN_CAMERAS)
    rng = np.random.default_rng(0)
    drawn = {c.name for _ in range(200) for c in SceneRandomization()._cameras(rng)}
    assert drawn <= set(DRAWN_CAMERAS)
    for robot in ("sawyer", "panda", "widowx"):
        close = PushScene(PushTask(robot, 0, camera="workspace-close"))
        far = PushScene(PushTask(robot, 0, camera="sim055"))
        own = PushScene(PushTask(robot, 0))
        assert own.camera_name in DRAWN_CAMERAS
        own.close()
        _assert_frames_workspace(close)
        push = [np.linalg.norm(s.goal_pixel() - s.object_pixel()) for s in (close, far)]
        assert push[0] > 8 and push[0] > 1.8 * push[1], (robot, push)
        close.close()
        far.close()
