"""The object model: its samples from the simulator, its training, and the planner using it."""

from __future__ import annotations

import dataclasses
import io
import json
import zipfile

import numpy as np
import pytest
import torch

from robonet.data.object_samples import MotionSamples
from robonet.errors import ConfigError, RoboNetError
from robonet.models.configs import ObjectMotionConfig
from robonet.models.exceptions import ModelError
from robonet.models.object_motion import ObjectMotionModel, object_glimpse
from robonet.train.object_motion import ObjectTrainConfig, evaluate, train_object_model


def test_glimpse_is_the_frame_around_the_pixel_and_zero_outside():
    frame = torch.arange(2 * 6 * 8, dtype=torch.float32).view(1, 2, 6, 8)
    crop = object_glimpse(frame.expand(2, -1, -1, -1), torch.tensor([[2.2, 3.6], [0.0, 0.0]]), 5)
    assert crop.shape == (2, 2, 5, 5)
    np.testing.assert_array_equal(crop[0], frame[0, :, 0:5, 2:7])  # centred on (2, 4)
    assert (crop[1, :, :2] == 0).all() and (crop[1, :, :, :2] == 0).all()  # beyond the corner
    np.testing.assert_array_equal(crop[1, :, 2:, 2:], frame[0, :, :3, :3])


def test_untrained_model_leaves_the_object_where_it_is():
    model = ObjectMotionModel()
    start = torch.tensor([[20.0, 30.0]])
    path = torch.tensor([[[20.0, 25.0, 1.0, 0.0], [20.0, 29.0, 1.0, 0.0], [20.0, 33.0, 1.0, 0.0]]])
    with torch.no_grad():
        track = model(start, path, torch.rand(1, 3, 9, 9))
    assert track.shape == (1, 2, 2)
    np.testing.assert_array_equal(track[0], start.expand(2, 2))


def test_a_bounded_step_cannot_run_away_and_the_bound_is_off_in_older_checkpoints(tmp_path):
    """Each predicted step feeds the next: a network whose continuation gain is 3 makes each
    step three times the last, and after 8 steps thousands of times the first. A few such samples stopped real
    training runs with an infinite loss. With ``step_bound`` no step exceeds the bound, and a
    small step passes almost as it is. A checkpoint saved before the bound existed loads, and
    fine-tunes, with it off."""
    start = torch.tensor([[20.0, 30.0]])
    path = torch.stack([torch.tensor([20.0, 22.0 + 0.5 * t, 1.0, 0.0]) for t in range(9)])[None]
    glimpse = torch.rand(1, 3, 9, 9)
    steps = {}
    for bound in (None, 16.0):
        model = ObjectMotionModel(ObjectMotionConfig(step_bound=bound))
        with torch.no_grad():
            model.step[-1].bias.copy_(torch.tensor([0.25, 0.0, 3.0]))  # 0.5 px along the sweep, gain 3
            track = model(start, path, glimpse)[0]
        steps[bound] = torch.diff(torch.cat([start, track]), dim=0).norm(dim=1)
    assert steps[None][-1] > 3.0 ** 7 * steps[None][0]
    assert float(steps[16.0].max()) < 16.0 and float(steps[16.0][0]) == pytest.approx(float(steps[None][0]), rel=1e-3)

    from robonet.models.loading import load_model

    old = ObjectMotionModel()
    config = dataclasses.asdict(old.config)
    del config["step_bound"]
    torch.save({"model_kind": "object", "model_config": config, "model": old.state_dict()}, tmp_path / "old.pt")
    assert load_model(tmp_path / "old.pt")[0].config.step_bound is None
    _, val = train_object_model(_pushes(64, 3), tmp_path / "tuned", ObjectMotionConfig(),
                                ObjectTrainConfig(steps=2, batch_size=16, save_every=2), init_from=tmp_path / "old.pt")
    assert np.isfinite(val["pushed_error_px"])


def test_teacher_forcing_starts_each_step_from_the_truth_and_the_planner_still_rolls_out():
    """Given the true track, each predicted position is one step from the truth before it: a
    change of the truth after step t moves only the predictions after t, and the last truth is
    never read. Without it the model chains its own answers, as the planner rolls it out."""
    model = ObjectMotionModel()
    with torch.no_grad():
        model.step[-1].bias.copy_(torch.tensor([0.25, 0.1, 0.5]))  # a step along and across, half the last kept
    start = torch.tensor([[20.0, 30.0]])
    path = torch.stack([torch.tensor([20.0, 24.0 + 1.5 * t, 1.0, 0.0]) for t in range(5)])[None]
    glimpse = torch.rand(1, 3, 9, 9)
    truth = start + torch.tensor([[0.0, 1.0], [0.0, 2.5], [0.3, 4.0], [0.3, 5.0]])[None]
    with torch.no_grad():
        forced = model(start, path, glimpse, truth)
        moved = truth.clone()
        moved[:, 1] += torch.tensor([1.0, -1.0])
        changed = (model(start, path, glimpse, moved) - forced).norm(dim=-1)[0]
        last = truth.clone()
        last[:, -1] += 5.0
        free = model(start, path, glimpse)
        chained = model(start, path, glimpse, free)
    assert changed[:2].max() == 0 and changed[2] > 0.1
    torch.testing.assert_close(model(start, path, glimpse, last).detach(), forced)
    # The model's own rollout as the truth gives the rollout back.
    torch.testing.assert_close(chained, free)
    assert (forced - free).norm(dim=-1)[0, 1:].min() > 0.01


def test_a_run_saved_before_teacher_forcing_resumes_as_it_was_trained(tmp_path):
    """A run saved before the setting existed trained through its own rollout: it resumes as
    such, and a resume asking for the other recipe is refused in one line."""
    samples = _pushes(64, 3)
    old = ObjectTrainConfig(steps=4, batch_size=16, save_every=2, teacher_forcing=False)
    train_object_model(samples, tmp_path / "run", ObjectMotionConfig(hidden=16, layers=1), old, stop_at=2,
                       progress=False)
    state = torch.load(tmp_path / "run" / "last.pt", weights_only=True)
    del state["train_config"]["teacher_forcing"]
    torch.save(state, tmp_path / "run" / "last.pt")
    with pytest.raises(ConfigError, match="other settings"):
        train_object_model(samples, tmp_path / "run", ObjectMotionConfig(hidden=16, layers=1),
                           dataclasses.replace(old, teacher_forcing=True), progress=False)
    train_object_model(samples, tmp_path / "run", ObjectMotionConfig(hidden=16, layers=1), old, progress=False)
    assert int(torch.load(tmp_path / "run" / "last.pt", weights_only=True)["step"]) == 4


def _pushes(n: int, seed: int, turn: float | None = None, offset: float | None = None) -> MotionSamples:
    """A world whose physics is known: the tool sweeps a straight low line; an object it passes
    within the tool's half-width of is carried to 2.5 px beyond the tool's end, along the sweep,
    else it stays. The tool is a paddle, 0.5 px wide along its heading and 3 px across it: the
    angle ``turn`` of the sweep from the heading (random unless given) decides what it catches.
    ``offset``: the object's distance across the sweep, px (random in +-5 unless given)."""
    rng = np.random.default_rng(seed)
    start = rng.uniform([15, 20], [33, 44], (n, 2))
    angle = rng.uniform(0, 2 * np.pi, n)
    direction = np.stack([np.sin(angle), np.cos(angle)], -1)  # (row, col)
    turns = rng.uniform(-np.pi, np.pi, n) if turn is None else np.full(n, turn)
    heading = np.arctan2(direction[:, 1], direction[:, 0]) + turns
    across = rng.uniform(-5, 5, n) if offset is None else np.full(n, offset)
    normal = np.stack([-direction[:, 1], direction[:, 0]], -1)
    begin = start - 6 * direction + across[:, None] * normal
    steps = np.linspace(0, 12, 5)[:, None, None]  # 4 steps of 3 px
    tool = begin[None] + steps * direction[None]
    footprints = np.concatenate([tool, np.ones((5, n, 1)), np.broadcast_to(heading[None, :, None], (5, n, 1))],
                                -1).transpose(1, 0, 2)
    hit = np.abs(across) < 0.5 + 2.5 * np.abs(np.sin(turns))
    track = np.repeat(start[:, None], 4, 1)
    for t in range(4):
        along = ((tool[t + 1] - start) * direction).sum(-1)  # the tool's front, along the sweep
        pushed = hit & (along > -2.5)
        track[pushed, t] = (start + np.maximum(along + 2.5, 0)[:, None] * direction)[pushed]
    glimpse = np.full((n, 3, 9, 9), 128, np.uint8)
    return MotionSamples(start.astype(np.float32), footprints.astype(np.float32), glimpse,
                         track.astype(np.float32), np.arange(n) // 4)


def test_object_model_learns_which_sweeps_push_and_resumes(tmp_path):
    """In the known world a short run (seconds) learns the pushes: final error under 30% of
    the true displacement where the object moved, and where it did not, a drift smaller than
    a push. What a sweep catches depends on the tool's heading, and so does the model's
    answer: 2 px beside the sweep, the paddle held across it pushes, along it misses. A run
    stopped midway and resumed ends where the uninterrupted run does."""
    samples = _pushes(6000, 0)
    config = ObjectMotionConfig(hidden=64, layers=2)
    train = ObjectTrainConfig(steps=450, batch_size=128, lr=5e-3, save_every=150)
    model, val = train_object_model(samples, tmp_path / "run", config, train)
    open_loop, rolled = train_object_model(samples, tmp_path / "open", config,
                                           dataclasses.replace(train, teacher_forcing=False), progress=False)
    for v in (val, rolled):
        assert v["pushed_share"] > 0.2
        assert v["pushed_error_px"] < 0.3 * v["pushed_copy_px"], v
    # The mean drift: the squared loss hedges where a sweep grazes the paddle's edge. Rolled out
    # on its own answers, a model trained one step at a time from the truth drifts further: a
    # hedged step leaves the object ahead of the paddle, where no true track had it, and the next
    # steps carry it on (exposure bias). Trained through its own rollout it learns not to.
    assert rolled["still_error_px"] < 0.2 * rolled["pushed_copy_px"], rolled
    assert rolled["still_error_px"] < val["still_error_px"] < 0.4 * val["pushed_copy_px"], (val, rolled)
    untrained = evaluate(ObjectMotionModel(config), samples)
    assert untrained["pushed_error_px"] == pytest.approx(untrained["pushed_copy_px"], rel=1e-5)
    moved = {}
    for turn, pushes in ((np.pi / 2, True), (0.0, False)):
        probe = _pushes(200, 5, turn=turn, offset=2.0)
        assert bool(probe.moved().all()) == pushes  # the world's own rule
        with torch.no_grad():
            for name, m in (("forced", model), ("open", open_loop)):
                moved[name, pushes] = float((m(*probe.tensors()[:3])[:, -1] - torch.from_numpy(probe.start))
                                            .norm(dim=-1).median())
    assert moved["open", True] > 4.0 and moved["open", False] < 1.0, moved
    # Trained from the truth it drifts where the paddle passes along too, but less than half a push.
    assert moved["forced", True] > 4.0 and moved["forced", False] < 0.5 * moved["forced", True], moved

    stopped = tmp_path / "stopped"
    train_object_model(samples, stopped, config, train, stop_at=200)
    assert torch.load(stopped / "last.pt", weights_only=False)["step"] == 200
    with pytest.raises(ConfigError, match="other settings"):
        train_object_model(samples, stopped, config.replace(hidden=32), train)
    with pytest.raises(ConfigError, match="stopped/last.pt: started on other samples"):
        train_object_model(_pushes(6000, 1), stopped, config, train)
    resumed, _ = train_object_model(samples, stopped, config, train)
    state = torch.load(stopped / "last.pt", weights_only=False)
    assert state["step"] == 450 and state["model_kind"] == "object"
    for a, b in zip(resumed.state_dict().values(), model.state_dict().values(), strict=True):
        torch.testing.assert_close(a, b)

    # Fine-tuning starts from the pretrained weights: on 200 samples of the same world, 60 steps
    # from them stay near its error where 60 steps from scratch have not learned the pushes.
    few, short = _pushes(200, 7), ObjectTrainConfig(steps=60, batch_size=64, lr=1e-3, save_every=60)
    _, tuned = train_object_model(few, tmp_path / "tuned", config, short, init_from=tmp_path / "run" / "last.pt")
    _, alone = train_object_model(few, tmp_path / "alone", config, short)
    assert tuned["pushed_error_px"] < 0.5 * alone["pushed_error_px"], (tuned, alone)
    with pytest.raises(ConfigError, match="fine-tuning keeps the architecture"):
        train_object_model(few, tmp_path / "narrow", config.replace(hidden=32), short,
                           init_from=tmp_path / "run" / "last.pt")


def test_the_samples_digest_names_their_values_and_nothing_else(tmp_path):
    """Equal samples digest alike, read back from a file too; one value changed, or the same
    values in another order, changes the digest."""
    samples = _pushes(50, 0)
    samples.save(tmp_path / "motion_panda_00000.npz")
    assert MotionSamples.load(tmp_path / "motion_panda_00000.npz").digest() == samples.digest() == \
        _pushes(50, 0).digest()
    track = samples.track.copy()
    track[7, 2, 1] += 1e-3
    assert dataclasses.replace(samples, track=track).digest() != samples.digest()
    assert samples.subset(np.arange(50)[::-1]).digest() != samples.digest()


def test_samples_round_trip_and_refuse_a_bad_file(tmp_path):
    samples = _pushes(8, 1)
    samples.save(tmp_path / "s.npz")
    back = MotionSamples.load(tmp_path / "s.npz")
    for name in ("start", "footprints", "glimpse", "track", "group"):
        np.testing.assert_array_equal(getattr(back, name), getattr(samples, name))
    np.savez(tmp_path / "bad.npz", start=np.zeros((3, 2)))
    with pytest.raises(RoboNetError, match="bad.npz"):
        MotionSamples.load(tmp_path / "bad.npz")
    np.savez(tmp_path / "short.npz", **{**{k: getattr(samples, k) for k in ("start", "footprints", "glimpse", "group")},
                                        "track": samples.track[:3]})
    with pytest.raises(RoboNetError, match="short.npz"):
        MotionSamples.load(tmp_path / "short.npz")
    np.savez(tmp_path / "old.npz", **{**{k: getattr(samples, k) for k in ("start", "glimpse", "track", "group")},
                                      "footprints": samples.footprints[..., :3]})
    with pytest.raises(RoboNetError, match="old.npz.*heading.*collect again"):
        MotionSamples.load(tmp_path / "old.npz")
    # A header that claims a terabyte of glimpses in a file of a few hundred bytes: refused
    # before anything of that size is allocated.
    header = np.lib.format.header_data_from_array_1_0(samples.glimpse)
    header["shape"] = (10**6, 3, 1000, 1000)
    member = io.BytesIO()
    np.lib.format.write_array_header_1_0(member, header)
    with zipfile.ZipFile(tmp_path / "huge.npz", "w") as archive:
        for name in ("start", "footprints", "track", "group"):
            with archive.open(f"{name}.npy", "w") as f:
                np.lib.format.write_array(f, getattr(samples, name))
        archive.writestr("glimpse.npy", member.getvalue() + b"\0" * 64)
    with pytest.raises(RoboNetError, match="huge.npz.*claims"):
        MotionSamples.load(tmp_path / "huge.npz")


def _first_tracks(task, planner):
    from robonet.control.candidates import first_decision
    from robonet.control.tasks.push import PushScene

    scene = PushScene(task)
    try:
        return first_decision(scene, planner)[1].pixels[:, :, 0]
    finally:
        scene.close()


def test_a_sweep_that_throws_the_object_out_of_the_frame_is_left_out_and_named(monkeypatch):
    """With the robotiq gripper as robosuite's file has it (undamped, unlimited fingers, bouncy
    pads), some of the oracle's 180 sampled sequences at kuka's start 77 of the training seed
    fling the object out of view (one to 235 px and then NaN): those samples are dropped with a
    warning naming the task, the others kept, every kept track inside the frame."""
    from robonet.control.motion_data import start_samples, thrown
    from robonet.control.push_config import MOTION_DATA_SEED, push_planner
    from robonet.control.tasks.push import PushScene, PushTask
    from robonet.sim.grippers import GRIPPERS

    monkeypatch.setitem(GRIPPERS, "robotiq140", dataclasses.replace(
        GRIPPERS["robotiq140"], max_force=None, joint_damping=None, contact_solref=None))
    task, planner = PushTask("kuka", 77, MOTION_DATA_SEED, camera="workspace-top"), push_planner(step=0.015)
    truth = _first_tracks(task, planner)
    out = thrown(truth, (48, 64))
    assert not np.isfinite(truth[out]).all() and 0 < out.sum() < 90  # a NaN among them, most kept
    scene = PushScene(task)
    try:
        with pytest.warns(UserWarning, match=f"{task.name}: {out.sum()} of 180 sampled sequences threw the object"):
            samples = start_samples(scene, planner, 0, ObjectMotionConfig().glimpse)
    finally:
        scene.close()
    assert len(samples) == 180 - out.sum() and not thrown(samples.track, (48, 64)).any()
    np.testing.assert_array_equal(samples.track, truth[~out].astype(np.float32))


def test_kukas_gripper_pushes_the_object_without_throwing_it():
    """The same start with the lab's robotiq settings: no sequence throws the object, and its
    largest step stays within what the other robots' sweeps give (at most 8-10 px)."""
    from robonet.control.motion_data import thrown
    from robonet.control.push_config import MOTION_DATA_SEED, push_planner
    from robonet.control.tasks.push import PushTask

    truth = _first_tracks(PushTask("kuka", 77, MOTION_DATA_SEED, camera="workspace-top"), push_planner(step=0.015))
    assert not thrown(truth, (48, 64)).any()
    steps = np.linalg.norm(np.diff(truth, axis=1), axis=-1)
    assert 0.5 < steps.max() < 10.0, steps.max()  # the object is pushed, not flung


def test_the_planner_plans_with_an_object_model_from_simulator_samples(tmp_path):
    """Samples from a real scene's first oracle decision: each sample's track is where the
    oracle's simulation put the object; a model trained on them loads as the planner's
    predictor and scores sampled sequences through the same cost as a video model."""
    from robonet.control.learned import ObjectMotionPredictor, load_predictor
    from robonet.control.motion_data import collect_motion_samples
    from robonet.control.policies.push import PushPolicySpec
    from robonet.control.push_config import MOTION_DATA_SEED, push_planner
    from robonet.control.tasks.push import PushScene, PushTask

    planner = push_planner(samples=6, horizon=3, iterations=2)
    samples = collect_motion_samples(tmp_path / "motion", ["panda"], 2, planner=planner, camera="workspace-top",
                                     workers=1, progress=False)
    assert len(samples) == 24 and samples.footprints.shape == (24, 4, 4) and samples.track.shape == (24, 3, 2)
    assert sorted(set(samples.group.tolist())) == [0, 1]
    assert samples.glimpse.dtype == np.uint8 and samples.glimpse.std() > 0  # a real frame, not padding
    # Where the footprints start: the commanded tool now, the same for every sample of a start.
    first = samples.footprints[samples.group == 0, 0]
    np.testing.assert_allclose(first, first[:1].repeat(len(first), 0))
    again = collect_motion_samples(tmp_path / "motion", ["panda"], 2, planner=planner, camera="workspace-top",
                                   workers=1, progress=False)  # from the files: nothing simulated again
    np.testing.assert_array_equal(again.track, samples.track)
    # Resumed with other settings, the folder would mix two collections: refused, naming them.
    manifest = tmp_path / "motion" / "collection.json"
    assert json.loads(manifest.read_text())["camera"] == "workspace-top"
    for other, says in (({"planner": push_planner(samples=8, horizon=3, iterations=2)}, r"\(planner differ"),
                        ({"planner": planner, "camera": "workspace-close"}, r"\(camera differ"),
                        ({"planner": planner, "seed": 5}, r"\(seed differ")):
        with pytest.raises(ConfigError, match=says):
            collect_motion_samples(tmp_path / "motion", ["panda"], 2, **{"camera": "workspace-top", **other},
                                   workers=1, progress=False)
    # More starts with the same settings are a resumption; a folder from before manifests resumes unchecked.
    manifest.unlink()
    collect_motion_samples(tmp_path / "motion", ["panda"], 2, planner=planner, camera="workspace-top",
                           workers=1, progress=False)
    assert not manifest.exists()

    _, _ = train_object_model(samples, tmp_path / "model", ObjectMotionConfig(hidden=16, layers=1),
                              ObjectTrainConfig(steps=5, batch_size=8, val_fraction=0.5))
    ckpt = str(tmp_path / "model" / "last.pt")
    # The step its planner takes unless told: the model records it, an ensemble's must agree.
    from robonet.control.learned import planner_step

    assert planner_step(ckpt, None, 0.06) == ObjectMotionConfig().planner_step == 0.015
    assert planner_step(ckpt, 0.03, 0.06) == 0.03 and planner_step(None, None, 0.06) == 0.06
    _, _ = train_object_model(samples, tmp_path / "wide", ObjectMotionConfig(hidden=16, layers=1, planner_step=0.03),
                              ObjectTrainConfig(steps=1, batch_size=8, val_fraction=0.5))
    assert planner_step(f"{ckpt},{ckpt}", None, 0.06) == 0.015
    with pytest.raises(ConfigError, match="different steps"):
        planner_step(f"{ckpt},{tmp_path / 'wide' / 'last.pt'}", None, 0.06)

    # On the learned planner's own episode: each decision's last CEM iteration, labelled by
    # the simulator from the state the planner saw (a fresh scene rolls the same out again).
    from robonet.control.episode import run_episode
    from robonet.control.motion_data import LabellingPlanner
    from robonet.control.oracle import SimOracle

    scene = PushScene(PushTask("panda", 0, MOTION_DATA_SEED, camera="workspace-top"))
    try:
        labelling = LabellingPlanner(PushPolicySpec("learned", planner, ckpt).build(scene), scene, 7,
                                     ObjectMotionConfig().glimpse)
        result = run_episode(scene, labelling, 1)
        tried = labelling.recording.sequences[-2]
    finally:
        scene.close()
    labelled = labelling.samples[0]
    assert result.steps == 1 and len(labelled) == 6 and set(labelled.group.tolist()) == {7}
    fresh = PushScene(PushTask("panda", 0, MOTION_DATA_SEED, camera="workspace-top"))
    try:
        fresh.start()
        truth = SimOracle(fresh.robot, [fresh.body], fresh.matrix, fresh.plan_size).predict(
            None, None, torch.from_numpy(tried)).pixels[:, :, 0]
    finally:
        fresh.close()
    np.testing.assert_allclose(labelled.track, truth, atol=1e-5)
    episodes = collect_motion_samples(tmp_path / "episodes", ["panda"], 1, planner=planner, camera="workspace-top",
                                      workers=1, progress=False, ckpt=ckpt, steps=2)
    assert len(episodes) == 12 and episodes.track.shape == (12, 3, 2)
    with pytest.raises(ConfigError, match=r"\(episodes differ"):  # another planner's episodes, same folder
        collect_motion_samples(tmp_path / "episodes", ["panda"], 1, planner=planner, camera="workspace-top",
                               workers=1, progress=False, ckpt=ckpt, steps=2, push_weight=1.0)
    # The benchmark's learned planner charges for the push point; its episodes are another planner's.
    pushing = collect_motion_samples(tmp_path / "pushing", ["panda"], 1, planner=planner, camera="workspace-top",
                                     workers=1, progress=False, ckpt=ckpt, steps=2, push_weight=1.0,
                                     push_path_weight=3.0)
    assert len(pushing) == 12 and not np.array_equal(pushing.footprints, episodes.footprints)
    with pytest.raises(ConfigError, match="push-point cost"):
        collect_motion_samples(tmp_path / "x", ["panda"], 1, push_weight=1.0)
    with pytest.raises(ConfigError, match="learned planner"):
        collect_motion_samples(tmp_path / "x", ["panda"], 1, ckpt=ckpt, policy="oracle")
    assert isinstance(load_predictor(ckpt), ObjectMotionPredictor)
    with pytest.raises(ModelError, match="contact gate"):
        load_predictor(ckpt, gate_sharpness=2.0)
    scene = PushScene(PushTask("panda", 0, camera="workspace-top"))
    try:
        frames, actions, states = scene.start()
        from robonet.control.policies.base import Observation

        policy = PushPolicySpec("learned", planner, ckpt, last_weight=1000.0).build(scene)
        assert policy.mpc.last_weight == 1000.0  # the cost's weighting reaches the planner
        obs = Observation(frames, actions, 1, scene, scene.rng, states)
        sequences = np.zeros((5, 3, 4))
        sequences[:, :, 0] = np.linspace(-0.03, 0.03, 5)[:, None]
        out = policy.mpc.rollout(sequences, *policy.context(obs))
        assert out.frames is None and out.maps.shape == (5, 3, 1, *scene.plan_size)
        assert policy.mpc.cost_of(out).shape == (5,)
        choice = policy.act(obs)
        assert choice.action.shape == (4,) and np.isfinite(choice.action).all()
        short = PushPolicySpec("learned", push_planner(samples=6, horizon=3, iterations=2, step=0.01), ckpt)
        plan = short.build(scene).act(obs).plan
        assert np.abs(plan[:, :2]).max() <= 0.01 + 1e-9 and np.abs(plan[:, 2]).max() > 0.01  # x, y only
    finally:
        scene.close()


def test_every_sample_file_is_its_own_start_whatever_groups_its_collection_gave(tmp_path):
    """Two collections number their starts from 0 alike, and a folder collected again with more
    starts per robot numbers them anew: loaded together, no two files share a group, so the
    validation split never holds out half a start."""
    from dataclasses import replace

    from robonet.data.object_samples import load_folders

    for folder, names in (("a", ("motion_panda_00000", "motion_sawyer_00000")), ("b", ("motion_panda_00000",))):
        (tmp_path / folder).mkdir()
        for name in names:
            part = _pushes(4, len(name))
            replace(part, group=np.zeros(4, np.int64)).save(tmp_path / folder / f"{name}.npz")
    samples = load_folders([str(tmp_path / "a"), str(tmp_path / "b")])
    assert len(samples) == 12
    assert [int((samples.group == g).sum()) for g in np.unique(samples.group)] == [4, 4, 4]


def test_a_diverging_run_stops_before_it_saves_nan_weights(tmp_path):
    samples = _pushes(256, 2)
    train = ObjectTrainConfig(steps=50, batch_size=64, lr=1e30, save_every=10)
    with pytest.raises(RoboNetError, match="diverged at step"):
        train_object_model(samples, tmp_path / "run", ObjectMotionConfig(hidden=16, layers=1), train)
    if (tmp_path / "run" / "last.pt").exists():  # a checkpoint from before the divergence holds finite weights
        state = torch.load(tmp_path / "run" / "last.pt", weights_only=False)
        assert all(torch.isfinite(v).all() for v in state["model"].values())


def test_a_checkpoint_whose_weights_do_not_fit_is_refused_in_one_line(tmp_path):
    from robonet.models.loading import load_model

    model = ObjectMotionModel()
    state = {"model_kind": "object", "model_config": {"name": "object"}, "model": model.state_dict()}
    state["model"]["step.0.weight"] = torch.zeros(256, 23)  # the first layer of an object model without headings
    torch.save(state, tmp_path / "old.pt")
    with pytest.raises(ModelError, match="old.pt: its weights do not fit.*train it again"):
        load_model(tmp_path / "old.pt")


def test_a_checkpoint_with_settings_this_version_does_not_know_is_refused_in_one_line(tmp_path):
    """A checkpoint saved by a version with more config fields (here two) names them instead of
    raising a TypeError, where it is loaded and where the planner reads its step."""
    from robonet.control.learned import planner_step
    from robonet.models.loading import load_model

    model = ObjectMotionModel()
    config = {**dataclasses.asdict(model.config), "contact": False, "symmetric": False}
    torch.save({"model_kind": "object", "model_config": config, "model": model.state_dict()}, tmp_path / "new.pt")
    for load in (lambda: load_model(tmp_path / "new.pt"), lambda: planner_step(str(tmp_path / "new.pt"), None)):
        with pytest.raises(ModelError, match=r"new.pt: object model settings this version does not know "
                                             r"\(contact, symmetric\)"):
            load()


def test_object_model_refuses_what_it_cannot_do():
    with pytest.raises(ModelError, match="glimpse"):
        ObjectMotionConfig(glimpse=4)
    from robonet.control.policies.push import PushPolicySpec

    with pytest.raises(ConfigError, match="last_weight"):
        PushPolicySpec("learned", ckpt="x.pt", last_weight=0.0)
    from robonet.control.learned import ObjectMotionPredictor

    with pytest.raises(ModelError, match="footprints"):
        ObjectMotionPredictor(ObjectMotionModel()).predict(torch.rand(1, 1, 3, 48, 64), torch.zeros(1, 0, 4),
                                                           torch.zeros(2, 3, 4))
    from robonet.train.config import TrainConfig
    from robonet.train.loop import task_for

    with pytest.raises(RoboNetError, match="robonet object train"):
        task_for(TrainConfig(data="x", model="object"))


def test_object_commands_give_one_line_errors(tmp_path, capsys):
    from robonet.cli import main

    assert main(["object", "train", "--samples", str(tmp_path / "none"), "--out", str(tmp_path / "run")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "no motion_*.npz samples" in err
    (tmp_path / "bad").mkdir()
    (tmp_path / "bad" / "motion_panda_00000.npz").write_bytes(b"not a zip")
    assert main(["object", "train", "--samples", str(tmp_path / "bad"), "--out", str(tmp_path / "run")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "motion_panda_00000.npz" in err
    assert main(["object", "collect", "--out", str(tmp_path / "c"), "--per-robot", "0"]) == 2
    assert "--per-robot" in capsys.readouterr().err
    assert main(["object", "collect", "--out", str(tmp_path / "c"), "--ckpt", "x.pt", "--steps", "0"]) == 2
    assert "--steps" in capsys.readouterr().err
    assert main(["object", "collect", "--out", str(tmp_path / "e"), "--ckpt", str(tmp_path / "none.pt")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "none.pt" in err and not (tmp_path / "e").exists()
    with pytest.raises(SystemExit):
        main(["object", "collect", "--out", str(tmp_path / "c"), "--camera", "nocam"])
    assert "unknown camera nocam" in capsys.readouterr().err
    assert not (tmp_path / "c").exists()


def _saved_object_models(tmp_path, n: int) -> list[str]:
    """``n`` small object models of different weights (the last layer, zero at init, random),
    saved as training checkpoints."""
    from robonet.train.checkpoint import save

    paths = []
    for i in range(n):
        torch.manual_seed(i)
        model = ObjectMotionModel(ObjectMotionConfig(hidden=16, layers=1))
        torch.nn.init.normal_(model.step[-1].weight, std=0.5)
        paths.append(str(save(tmp_path / f"m{i}.pt", model, ObjectTrainConfig(seed=i), 10 + i)))
    return paths


def test_an_ensemble_ships_as_one_file_and_plans_as_its_models_mean(tmp_path):
    """Several checkpoints written as one ensemble's file load as its models, and the planner's
    predictor from it is the same as naming the checkpoints comma-separated: the members' maps,
    averaged. It counts as an ensemble where a disagreement cost needs one, and where one model
    is needed (fine-tuning from it reads its config) it is refused in one line."""
    from robonet.control.learned import EnsemblePredictor, load_predictor, model_count, planner_step
    from robonet.control.policies.push import PushPolicySpec, _predictor
    from robonet.models.ensemble import ModelEnsemble
    from robonet.models.loading import load_model, model_config, read_state
    from robonet.models.pixel_maps import point_maps
    from robonet.models.shipped import checkpoint_card, write_pretrained

    a, b = _saved_object_models(tmp_path, 2)
    dest = write_pretrained([a, b], tmp_path / "pair.pt", {"name": "pair"})
    card = checkpoint_card(dest)
    assert card["name"] == "pair" and [m["step"] for m in card["members"]] == [10, 11]
    assert [m["train_config"]["seed"] for m in card["members"]] == [0, 1]
    ensemble, _ = load_model(dest)
    assert isinstance(ensemble, ModelEnsemble) and len(ensemble) == 2 and not ensemble.training
    for member, path in zip(ensemble.members, (a, b), strict=True):
        alone, _ = load_model(path)
        for x, y in zip(member.state_dict().values(), alone.state_dict().values(), strict=True):
            torch.testing.assert_close(x, y, rtol=0, atol=0)

    predictor = load_predictor(dest)
    assert isinstance(predictor, EnsemblePredictor) and len(predictor.members) == 2
    torch.manual_seed(3)
    frames, future = torch.rand(1, 1, 3, 48, 64), torch.zeros(5, 4, 4)
    maps = point_maps(torch.tensor([[20.0, 30.0]]), (48, 64))[None]
    tool = torch.cat([torch.tensor([[[20.0, 24.0, 1.0, 0.0]]]).expand(5, 1, 4),
                      torch.tensor([20.0, 24.0, 1.0, 0.0]) + torch.randn(5, 4, 4) * torch.tensor([4.0, 4.0, 0, 0])],
                     dim=1)  # the tool now and after each of 4 steps, from 6 px left of the object
    out = predictor.predict(frames, torch.zeros(1, 0, 4), future, maps, tool_points=tool)
    alone = [load_predictor(p).predict(frames, torch.zeros(1, 0, 4), future, maps, tool_points=tool).maps
             for p in (a, b)]
    assert not torch.allclose(alone[0], alone[1])  # the members disagree, so the mean says something
    torch.testing.assert_close(out.maps, (alone[0] + alone[1]) / 2)
    torch.testing.assert_close(out.member_maps, torch.stack(alone))
    named = _predictor(f"{a},{b}", "auto", 1.0).predict(frames, torch.zeros(1, 0, 4), future, maps, tool_points=tool)
    torch.testing.assert_close(named.maps, out.maps)
    # An ensemble's file among other checkpoints gives each of its models, not a nested mean.
    assert len(_predictor(f"{dest},{a}", "auto", 1.0).members) == 3
    assert model_count(f"{dest},{a}") == 3 and model_count(a) == 1

    assert planner_step(str(dest), None, 0.06) == 0.015
    PushPolicySpec("learned", ckpt=str(dest), disagreement=1.0)  # an ensemble: accepted
    with pytest.raises(ConfigError, match="needs an ensemble"):
        PushPolicySpec("learned", ckpt=a, disagreement=1.0)

    with pytest.raises(ModelError, match=r"pair.pt: an ensemble of 2 models, where one model is needed"):
        model_config(read_state(dest), str(dest))  # as fine-tuning from it reads it


def test_an_ensemble_file_that_is_not_one_is_refused_in_one_line(tmp_path):
    from robonet.models.configs import InverseConfig
    from robonet.models.ensemble import ModelEnsemble
    from robonet.models.inverse import InverseModel
    from robonet.models.loading import load_model
    from robonet.models.shipped import write_pretrained

    (a,) = _saved_object_models(tmp_path, 1)
    torch.save({"model_kind": "ensemble", "members": []}, tmp_path / "empty.pt")
    with pytest.raises(ModelError, match="empty.pt: an ensemble's file without its models"):
        load_model(tmp_path / "empty.pt")
    pair = write_pretrained([a, a], tmp_path / "pair.pt", {})
    torch.save({"model_kind": "ensemble", "members": [torch.load(pair, weights_only=True), torch.load(a)]},
               tmp_path / "nested.pt")
    with pytest.raises(ModelError, match="nested.pt: an ensemble inside an ensemble"):
        load_model(tmp_path / "nested.pt")
    torch.save({"model_kind": "planet", "model_config": {}, "model": {}}, tmp_path / "planet.pt")
    with pytest.raises(ModelError, match="planet.pt: a model of unknown kind 'planet'"):
        load_model(tmp_path / "planet.pt")
    with pytest.raises(ModelError, match="one kind"):
        ModelEnsemble([ObjectMotionModel(), InverseModel(InverseConfig())])
    with pytest.raises(ModelError, match="at least one"):
        ModelEnsemble([])
    with pytest.raises(ModelError, match="nothing to ship"):
        write_pretrained([], tmp_path / "none.pt", {})


class _RunsCode:
    """An object whose unpickling calls a function: what a hostile checkpoint would hold."""

    def __init__(self, path):
        self.path = str(path)

    def __reduce__(self):
        return (open, (self.path, "w"))


def test_a_checkpoint_that_would_run_code_is_refused_and_runs_none(tmp_path):
    from robonet.control.learned import load_predictor
    from robonet.models.loading import load_model

    model = ObjectMotionModel()
    state = {"model_kind": "object", "model_config": dataclasses.asdict(model.config), "model": model.state_dict(),
             "card": {"note": _RunsCode(tmp_path / "ran")}}
    torch.save(state, tmp_path / "hostile.pt")
    for load in (lambda: load_model(tmp_path / "hostile.pt"), lambda: load_predictor(tmp_path / "hostile.pt")):
        with pytest.raises(ModelError, match="hostile.pt: holds objects other than tensors and plain data"):
            load()
    assert not (tmp_path / "ran").exists()
    del state["card"]
    torch.save(state, tmp_path / "plain.pt")
    assert isinstance(load_model(tmp_path / "plain.pt")[0], ObjectMotionModel)


def test_robonet_model_ensemble_writes_one_file_of_the_models_and_refuses_what_is_not_one(tmp_path, capsys):
    from robonet.cli import main
    from robonet.control.learned import load_predictor
    from robonet.models.shipped import checkpoint_card, pretrained_path

    a, b = _saved_object_models(tmp_path, 2)
    out = tmp_path / "pair.pt"
    assert main(["model", "ensemble", a, b, "--out", str(out)]) == 0
    assert "an ensemble of 2 object models" in capsys.readouterr().out
    card = checkpoint_card(out)
    assert card["models"] == 2 and card["kind"] == "object" and "cameras" not in card  # none on the members
    assert card["command"].startswith("robonet model ensemble ")
    assert len(load_predictor(out).members) == 2
    # An ensemble's file among the checkpoints gives its models, with what its card says of them.
    assert main(["model", "ensemble", str(out), a, "--out", str(tmp_path / "three.pt")]) == 0
    capsys.readouterr()
    assert len(load_predictor(tmp_path / "three.pt").members) == 3
    assert [m["step"] for m in checkpoint_card(tmp_path / "three.pt")["members"]] == [10, 11, 10]
    for bad, says in (([a, str(pretrained_path("push-base"))], "one kind"),
                      ([a, str(tmp_path / "none.pt")], "none.pt: no such checkpoint"), ([a], "at least two models")):
        assert main(["model", "ensemble", *bad, "--out", str(tmp_path / "bad.pt")]) == 2
        err = capsys.readouterr().err.strip()
        assert err.count("\n") == 0 and says in err
        assert not (tmp_path / "bad.pt").exists()
    assert main(["model", "ensemble", a, b, "--out", str(tmp_path)]) == 2
    assert "a folder; name the ensemble's file" in capsys.readouterr().err


def test_fine_tuning_from_an_ensemble_is_refused_before_the_data_is_read(tmp_path):
    from robonet.models.shipped import write_pretrained
    from robonet.train import TrainConfig, train

    dest = write_pretrained(_saved_object_models(tmp_path, 2), tmp_path / "pair.pt", {})
    config = TrainConfig(data=str(tmp_path / "no-data"), out=str(tmp_path / "run"), steps=1)
    with pytest.raises(RoboNetError, match="an ensemble's file holds several models"):
        train(config, init_from=str(dest))
    with pytest.raises(RoboNetError, match="use `robonet object train`"):  # an object model: not this loop's
        train(config, init_from=str(tmp_path / "m0.pt"))
