"""The hub's quality checks, offline: clean real and synthetic files pass, each planted
defect fails the check meant to catch it, and `robonet check` reports the same."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from robonet.cli import main
from robonet.hub.checks import CHECK_NAMES, CheckConfig, check_bytes, check_file
from robonet.hub.defects import DEFECTS, file_bytes, planted
from robonet.hub.hostile import ATTACKS, hostile_bytes
from robonet.synthetic import SyntheticConfig, make_trajectory


def test_real_samples_pass_every_check(samples: list[Path]) -> None:
    for path in samples:
        report = check_file(str(path))
        assert report.passed, (path.name, [(c.name, c.value, c.detail) for c in report.checks if c.verdict == "fail"])
        assert [c.name for c in report.checks] == list(CHECK_NAMES)


@pytest.mark.parametrize("seed", range(4))
def test_synthetic_trajectories_pass(seed: int) -> None:
    assert check_bytes(file_bytes(make_trajectory(seed)), "clean").passed


@pytest.mark.parametrize("defect", sorted(DEFECTS))
def test_planted_defect_fails_its_check(defect: str) -> None:
    report = check_bytes(planted(defect, seed=7), defect)
    result = report.result(DEFECTS[defect])
    assert result.verdict == "fail", report.to_dict()
    assert result.threshold, "a failed check states its threshold"


def test_every_result_names_value_and_threshold(samples: list[Path]) -> None:
    report = check_file(str(samples[0]))
    for c in report.checks:
        assert c.verdict in ("pass", "fail", "skip")
        assert c.threshold
    robot = report.result("robot_visible")
    assert 0.1 < robot.value <= 1 and robot.detail.startswith("worst cam")


def test_unreadable_file_skips_the_rest() -> None:
    report = check_bytes(b"\x89HDF\r\n\x1a\n" + b"\0" * 100, "junk")
    assert report.failed == ["readable"]
    assert {report.result(n).verdict for n in CHECK_NAMES[1:-1]} == {"skip"}


def test_allowed_sizes_and_minimum_are_configurable() -> None:
    data = file_bytes(make_trajectory(0))  # 96x128
    assert check_bytes(data, "x", CheckConfig(allowed_sizes=((96, 128),))).passed
    assert check_bytes(data, "x", CheckConfig(allowed_sizes=((240, 320),))).failed == ["frame_size"]
    assert check_bytes(data, "x", CheckConfig(min_size=(120, 160))).failed == ["frame_size"]


def test_a_gripper_column_beside_the_declared_action_space_is_allowed() -> None:
    traj = make_trajectory(1)
    with_gripper = dataclasses.replace(traj, actions=np.hstack([traj.actions, np.ones((len(traj.actions), 1))]))
    assert check_bytes(file_bytes(with_gripper), "g").passed


def test_duplicate_is_flagged_against_known_hashes() -> None:
    report = check_bytes(file_bytes(make_trajectory(2)), "a")
    again = check_bytes(file_bytes(make_trajectory(2)), "b", known_sha256={report.sha256})
    assert again.failed == ["duplicate"]


def test_multi_camera_defect_names_the_camera() -> None:
    traj = make_trajectory(3, config=SyntheticConfig(ncam=2))
    frozen = dataclasses.replace(traj, images=[traj.images[0], traj.images[1][:1].repeat(traj.T, axis=0)])
    result = check_bytes(file_bytes(frozen), "f").result("frozen")
    assert result.verdict == "fail" and result.detail == "worst cam1"


def test_check_command(tmp_path: Path, samples: list[Path], capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "frozen.hdf5"
    bad.write_bytes(planted("frozen_video"))
    assert main(["check", str(samples[0])]) == 0
    assert "PASS" in capsys.readouterr().out
    assert main(["check", "--json", str(samples[0]), str(bad), str(samples[0])]) == 1
    reports = json.loads(capsys.readouterr().out)
    assert [r["passed"] for r in reports] == [True, False, False]
    assert "frozen" in reports[1]["failed"] and reports[2]["failed"] == ["duplicate"]
    assert main(["check", "--allowed-size", "240x320", str(bad)]) == 1
    assert "frame_size        fail" in capsys.readouterr().out


@pytest.mark.parametrize(("where", "value", "why"), [
    ("metadata", 1 + 2j, "metadata 'extra': a value of type complex"),
    ("metadata", "x" * 20_000, "text of 20000 characters"),
    ("misc", np.arange(1000.0), "misc 'extra': 1000 values"),
    ("misc", np.zeros(2 * 2**20, np.uint8), "misc/extra declares 2.0 MB"),
])
def test_values_the_catalog_cannot_hold_fail_metadata(tmp_path: Path, samples: list[Path], where: str,
                                                      value: object, why: str) -> None:
    import h5py

    path = tmp_path / "odd.hdf5"
    path.write_bytes(samples[0].read_bytes())
    with h5py.File(path, "r+") as h5:
        if where == "metadata":
            h5["metadata"].attrs["extra"] = value
        else:
            h5.require_group("misc").create_dataset("extra", data=value, compression="gzip")
    result = check_file(str(path)).result("metadata")
    assert result.verdict == "fail" and why in result.detail, result


def test_a_file_cannot_choose_its_own_hash_or_path(tmp_path: Path, samples: list[Path]) -> None:
    """misc/sha256 (or any column the catalog computes) inside a file is refused everywhere:
    QC fails it, the catalog lists it as bad, and storage keys take hex digests only."""
    import h5py

    from robonet.catalog import Catalog
    from robonet.hub.storage import COLLECTION, Storage

    path = tmp_path / "forged.hdf5"
    path.write_bytes(samples[0].read_bytes())
    with h5py.File(path, "r+") as h5:
        h5.require_group("misc").create_dataset("sha256", data="../../../../etc/passwd")
    result = check_file(str(path)).result("metadata")
    assert result.verdict == "fail" and "'sha256' clashes" in result.detail
    cat = Catalog.build(tmp_path, progress=False)
    assert len(cat) == 0 and "misc 'sha256' clashes" in cat.bad.loc["forged.hdf5", "reason"]
    with pytest.raises(ValueError, match="not a sha256"):
        Storage.key(COLLECTION, "../../../../etc/passwd")
    assert Storage.key(COLLECTION, "ab" * 32).endswith("ab" * 32 + ".hdf5")


@pytest.mark.parametrize("attack", [n for n, a in ATTACKS.items() if a.stopped_by == "qc"])
def test_hub_attacks_are_readable_but_refused_by_the_checks(samples: list[Path], attack: str) -> None:
    """The attacks of robonet.hub.hostile that a reader may open: the checks must refuse each."""
    import io

    import robonet

    data = hostile_bytes(attack, samples[0].read_bytes())
    robonet.read(io.BytesIO(data))
    report = check_bytes(data, attack)
    details = " ".join(c.detail for c in report.checks if c.verdict == "fail")
    assert not report.passed and ATTACKS[attack].problem in details, details
